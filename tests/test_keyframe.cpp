// The keyframe method: its robust estimator and refinement on points with known motion and
// the RGB-D noise model, and the whole method on rendered frames with known trajectories
// (recovery within the noise, keyframe switching, a failed frame bridged by the motion
// prior, determinism per seed).
#include "core/depth_icp.hpp"
#include "core/features.hpp"
#include "core/kabsch.hpp"
#include "core/metrics.hpp"
#include "core/odometry.hpp"
#include "core/robust_motion.hpp"
#include "drivers/synth_source.hpp"
#include "test_support.hpp"

#include <opencv2/imgproc.hpp>

#include <functional>
#include <future>
#include <random>

using namespace rgbdvo;

namespace {

double angleDeg(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return Eigen::AngleAxisd(A.linear().transpose() * B.linear()).angle() * 180.0 / M_PI;
}
double transErr(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return (A.translation() - B.translation()).norm();
}

Eigen::Isometry3d motion(double yaw_deg, double pitch_deg, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(pitch_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = t;
  return T;
}

// Pairs (src = current frame, dst = reference) of a known motion T_ref_cur, each point noisy as
// the RGB-D model says (1 px lateral, 1.4e-3 z^2 axial), a fraction of them replaced by outliers.
struct Pairs {
  std::vector<Eigen::Vector3d> src, dst;
  std::vector<Eigen::Matrix3d> cs, cd;
  std::vector<double> var;
  std::vector<bool> outlier;
};
Pairs makePairs(const Eigen::Isometry3d& T_ref_cur, int n, double outlier_fraction, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> ux(-1.2, 1.2), uz(0.8, 3.5), u01(0, 1);
  std::normal_distribution<double> g(0, 1);
  auto noisy = [&](const Eigen::Vector3d& p, const Eigen::Matrix3d& C) {
    Eigen::LLT<Eigen::Matrix3d> L(C);
    return Eigen::Vector3d(p + L.matrixL() * Eigen::Vector3d(g(rng), g(rng), g(rng)));
  };
  Pairs P;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d pc(ux(rng), 0.6 * ux(rng), uz(rng));
    const Eigen::Vector3d pr = T_ref_cur * pc;
    const Eigen::Matrix3d Cc = pointCovariance(pc, 1.0, 525.0, 1.4e-3), Cr = pointCovariance(pr, 1.0, 525.0, 1.4e-3);
    const bool out = u01(rng) < outlier_fraction;
    P.src.push_back(noisy(pc, Cc));
    P.dst.push_back(out ? Eigen::Vector3d(ux(rng), ux(rng), uz(rng)) : noisy(pr, Cr));
    P.cs.push_back(Cc);
    P.cd.push_back(Cr);
    P.var.push_back(Cc.trace() + Cr.trace());
    P.outlier.push_back(out);
  }
  return P;
}

// Rendered frames of a synthetic scenario with their exact poses.
struct Rendered {
  std::vector<Frame> frames;
  Trajectory gt;
  CameraIntrinsics cam;
};
Rendered render(const std::string& scenario, int n) {
  SourceOptions o;
  o.frames = n;
  auto src = makeSynthSource(scenario, o);
  Rendered r;
  r.cam = src->camera();
  for (;;) {
    SourceItem it = src->next();
    if (it.kind != SourceItem::Kind::kFrame) break;
    r.frames.push_back(it.frame);
  }
  r.gt = synthGroundTruth(scenario, n, 0);
  return r;
}
const Rendered& textured90() {
  static const Rendered r = render("textured", 90);
  return r;
}

struct Run {
  Trajectory est;
  std::vector<FrameResult> res;
};
// `change`, when given, may alter each frame (a copy whose images share the rendered buffers:
// assign new cv::Mats, never write into them) before the odometry sees it.
Run runVo(const Rendered& s, const VoParams& p, const std::function<void(Frame&)>& change) {
  Odometry odo(s.cam, p);
  Run out;
  for (const Frame& f0 : s.frames) {
    Frame f = f0;
    if (change) change(f);
    out.res.push_back(odo.process(f));
    out.est.push_back({f.utime * 1e-6, out.res.back().T_world_cur});
  }
  return out;
}
// Frame `corrupt`'s colour image black (no keypoints).
Run runVo(const Rendered& s, const VoParams& p, int corrupt = -1) {
  return runVo(s, p, [corrupt](Frame& f) {
    if (static_cast<int>(f.seq) == corrupt) f.rgb = cv::Mat(f.rgb.size(), f.rgb.type(), cv::Scalar::all(0));
  });
}

}  // namespace

TEST_CASE("msacKabsch keeps the best hypothesis among 40 % outliers") {
  std::mt19937_64 rng(7);
  const Eigen::Isometry3d T = motion(4, -2, {0.05, -0.02, 0.08});
  Pairs P = makePairs(T, 300, 0.4, rng);
  MsacOptions o;
  std::mt19937_64 r2(3);
  const MsacResult m = msacKabsch(P.src, P.dst, P.var, o, r2);
  REQUIRE(m.ok);
  CHECK(angleDeg(m.T, T) < 0.2);
  CHECK(transErr(m.T, T) < 0.005);
  int wrong = 0;
  for (int i : m.inliers) wrong += P.outlier[i];
  CHECK(wrong <= 3);  // an outlier can land inside the bound by chance
  CHECK(m.inliers.size() > 150);
  // A perfect prior wins over the draws and is then refitted; a bad one loses.
  std::mt19937_64 r3(3);
  const MsacResult withPrior = msacKabsch(P.src, P.dst, P.var, o, r3, &T);
  CHECK(angleDeg(withPrior.T, T) < 0.2);
  const Eigen::Isometry3d bad = motion(-10, 5, {0.3, 0.1, -0.2});
  std::mt19937_64 r4(3);
  const MsacResult badPrior = msacKabsch(P.src, P.dst, P.var, o, r4, &bad);
  CHECK_FALSE(badPrior.prior_best);
  CHECK(angleDeg(badPrior.T, T) < 0.2);
}

TEST_CASE("refineMahalanobis converges from a perturbed start and beats plain Kabsch under depth noise") {
  std::mt19937_64 rng(11);
  double err_refined = 0, err_kabsch = 0;
  const int trials = 40;
  for (int k = 0; k < trials; ++k) {
    const Eigen::Isometry3d T = motion(3, 1.5, {0.04, 0.01, -0.06});
    Pairs P = makePairs(T, 150, 0.0, rng);
    std::vector<int> all(P.src.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    Eigen::Isometry3d K;
    REQUIRE(kabsch(P.src, P.dst, all, &K));
    // Start 3 degrees and 5 cm away from the truth.
    const Eigen::Isometry3d start = motion(3, -1, {0.03, -0.02, 0.02}) * T;
    RefineOptions o;
    o.iterations = 10;
    const RefineResult r = refineMahalanobis(P.src, P.dst, P.cs, P.cd, all, start, o);
    CHECK(angleDeg(r.T, T) < 0.3);
    CHECK(transErr(r.T, T) < 0.01);
    // With a correct noise model the RMS Mahalanobis error is about sqrt(3).
    CHECK(r.mahalanobis_rms > 1.2);
    CHECK(r.mahalanobis_rms < 2.2);
    err_refined += transErr(r.T, T);
    err_kabsch += transErr(K, T);
  }
  INFO("mean translation error: refined " << err_refined / trials << " m, Kabsch " << err_kabsch / trials << " m");
  CHECK(err_refined < 0.8 * err_kabsch);
}

TEST_CASE("adjustPoses recovers several views from their point pairs, and holds a group linked to no held view") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> nd(0, 1);
  const int V = 4, N = 150;
  std::vector<Eigen::Vector3d> world(N);
  for (auto& w : world) w = Eigen::Vector3d(nd(rng), nd(rng), 3 + 0.5 * nd(rng));
  std::vector<Eigen::Isometry3d> truth(V), T(V);
  std::vector<std::vector<Eigen::Vector3d>> pts(V);
  std::vector<std::vector<Eigen::Matrix3d>> cov(V);
  for (int v = 0; v < V; ++v) {
    truth[v] = Eigen::Isometry3d::Identity();
    truth[v].linear() = Eigen::AngleAxisd(0.1 * v, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
    truth[v].translation() = Eigen::Vector3d(0.1 * v, 0.05 * v, 0.02 * v);
    for (const auto& w : world) {
      pts[v].push_back(truth[v].inverse() * w);
      cov[v].push_back(pointCovariance(pts[v].back(), 1.0, 525.0, 1.4e-3));
    }
    Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
    d.linear() = Eigen::AngleAxisd(0.02, Eigen::Vector3d(nd(rng), nd(rng), nd(rng)).normalized()).toRotationMatrix();
    d.translation() = 0.02 * Eigen::Vector3d(nd(rng), nd(rng), nd(rng));
    T[v] = v == 0 ? truth[v] : truth[v] * d;
  }
  auto link = [&](int a, int b) {
    PoseLink l{a, b, &pts[a], &cov[a], &pts[b], &cov[b], {}};
    for (int i = 0; i < N; ++i) l.pairs.push_back({i, i});
    return l;
  };
  SECTION("every pair linked, view 0 held: all views back at the truth") {
    std::vector<PoseLink> links;
    for (int b = 1; b < V; ++b)
      for (int a = 0; a < b; ++a) links.push_back(link(a, b));
    std::vector<char> fixed(V, 0);
    fixed[0] = 1;
    PoseAdjustOptions o;
    o.iterations = 5;
    const double rms = adjustPoses(&T, fixed, links, o);
    CHECK(rms < 1e-6);
    for (int v = 0; v < V; ++v) CHECK((T[v].inverse() * truth[v]).translation().norm() < 1e-6);
  }
  SECTION("views 2 and 3 linked only to each other: the pair keeps view 2 and fits view 3 to it") {
    const std::vector<Eigen::Isometry3d> start = T;
    std::vector<PoseLink> links{link(0, 1), link(2, 3)};
    std::vector<char> fixed(V, 0);
    fixed[0] = 1;
    PoseAdjustOptions o;
    o.iterations = 5;
    adjustPoses(&T, fixed, links, o);
    CHECK((T[1].inverse() * truth[1]).translation().norm() < 1e-6);
    CHECK(T[2].matrix() == start[2].matrix());
    const Eigen::Isometry3d rel = T[2].inverse() * T[3], rel_true = truth[2].inverse() * truth[3];
    CHECK((rel.inverse() * rel_true).translation().norm() < 1e-6);
  }
}

TEST_CASE("scaleMotion extrapolates a relative motion") {
  const Eigen::Isometry3d T = motion(6, 0, {0.02, 0, 0.04});
  const Eigen::Isometry3d T2 = scaleMotion(T, 2.0);
  CHECK(angleDeg(T2, Eigen::Isometry3d::Identity()) == Approx(12.0).epsilon(1e-9));
  CHECK(T2.translation().x() == Approx(0.04));
  CHECK(angleDeg(scaleMotion(T, 1.0), T) < 1e-9);
}

TEST_CASE("keyframe method recovers a rendered trajectory and switches keyframes") {
  const Rendered& s = textured90();
  VoParams p;  // defaults: the keyframe method
  REQUIRE(p.vo_method() == VoMethod::kKeyframe);
  const Run run = runVo(s, p);
  const double ate = computeAte(s.gt, run.est).rmse_m;
  VoParams paper = namedParams("manual");
  const double ate_paper = computeAte(s.gt, runVo(s, paper).est).rmse_m;
  INFO("ATE keyframe " << ate << " m, paper " << ate_paper << " m");
  CHECK(ate < 0.006);
  CHECK(ate < ate_paper);
  int keyframes = 0, skipped_back = 0, failed = 0;
  for (const FrameResult& r : run.res) {
    keyframes += r.is_keyframe;
    if (r.status == VoStatus::kSuccess && r.ref_seq + 1 < r.seq) ++skipped_back;
    failed += r.status != VoStatus::kSuccess && r.status != VoStatus::kFirstFrame;
  }
  CHECK(failed == 0);
  CHECK(keyframes >= 2);                       // the keyframe changed as the view moved
  CHECK(keyframes < static_cast<int>(s.frames.size()) / 3);
  CHECK(skipped_back > static_cast<int>(s.frames.size()) / 2);  // most frames matched an older keyframe
  // Every result names a keyframe that was one.
  std::vector<bool> was_kf(s.frames.size(), false);
  for (const FrameResult& r : run.res) {
    if (r.status == VoStatus::kSuccess) CHECK(was_kf[r.ref_seq]);
    if (r.is_keyframe) was_kf[r.seq] = true;
  }
}

TEST_CASE("keyframe method bridges a failed frame with the motion prior") {
  const Rendered& s = textured90();
  VoParams p;
  p.depth_icp = 0;  // the black frame's depth would give its motion (tested below)
  // A frame from 40 on at which no keyframe is adopted: an adoption's anchoring moves the last
  // pose too, and "held" below means the previous pose exactly.
  int bad = 40;
  {
    VoParams q = p;
    q.motion_prior = 0;
    const Run clean = runVo(s, q);
    while (bad + 2 < static_cast<int>(s.frames.size()) && (clean.res[bad - 1].is_keyframe || clean.res[bad].map_anchors > 0)) ++bad;
  }
  const Run run = runVo(s, p, bad);
  const FrameResult& r = run.res[bad];
  CHECK(r.status == VoStatus::kInsufficientFeatures);
  // The carried pose is much closer to the truth than holding the previous pose would be.
  const Eigen::Isometry3d gt_prev = s.gt[bad - 1].T_world_cam, gt_bad = s.gt[bad].T_world_cam;
  const Eigen::Isometry3d T0 = s.gt[0].T_world_cam.inverse();
  const double step = transErr(gt_prev, gt_bad);
  REQUIRE(step > 0.003);
  const double carried = transErr(T0 * gt_bad, run.est[bad].T_world_cam);
  const double held = transErr(T0 * gt_bad, run.est[bad - 1].T_world_cam);
  INFO("frame step " << step << " m, carried error " << carried << " m, held error " << held << " m");
  CHECK(carried < 0.5 * held);
  // Without the prior the pose is held.
  p.motion_prior = 0;
  const Run held_run = runVo(s, p, bad);
  INFO("bad frame " << bad);
  CHECK(transErr(held_run.est[bad].T_world_cam, held_run.est[bad - 1].T_world_cam) < 1e-12);
  // Tracking resumes after the failed frame.
  CHECK(run.res[bad + 1].status == VoStatus::kSuccess);
  CHECK(computeAte(s.gt, run.est).rmse_m < 0.008);
}

TEST_CASE("keyframe method is deterministic per seed") {
  const Rendered& s = textured90();
  VoParams p;
  p.seed = 3;
  const Run a = runVo(s, p), b = runVo(s, p);
  for (size_t i = 0; i < a.est.size(); ++i) CHECK(a.est[i].T_world_cam.matrix() == b.est[i].T_world_cam.matrix());
}

TEST_CASE("optical-flow tracking detects only for keyframes and keeps the accuracy of matching every frame") {
  const Rendered& s = textured90();
  VoParams flow;  // defaults: keyframes tracked by optical flow
  REQUIRE(flow.track_flow == 1);
  VoParams match = flow;
  match.track_flow = 0;
  Odometry odo(s.cam, flow);
  Run run;
  int detected = 0, keyframes = 0;
  for (const Frame& f : s.frames) {
    run.res.push_back(odo.process(f));
    run.est.push_back({f.utime * 1e-6, run.res.back().T_world_cur});
    keyframes += run.res.back().is_keyframe;
    CHECK(run.res.back().status != VoStatus::kRansacFailed);
  }
  detected = static_cast<int>(odo.detections());
  const double ate_flow = computeAte(s.gt, run.est).rmse_m;
  const double ate_match = computeAte(s.gt, runVo(s, match).est).rmse_m;
  INFO("ATE flow " << ate_flow << " m, matching every frame " << ate_match << " m; " << detected << " detections, "
                   << keyframes << " keyframes in " << s.frames.size() << " frames");
  CHECK(ate_flow < 0.006);
  CHECK(ate_flow < 1.5 * ate_match + 0.001);
  // AKAZE ran on the keyframes (and on frames whose tracking left too few inliers), not on every frame.
  CHECK(detected >= keyframes);
  CHECK(detected < static_cast<int>(s.frames.size()) / 4);
}

TEST_CASE("optical-flow tracking from precomputed features gives process()'s trajectory") {
  const Rendered& s = textured90();
  VoParams p;
  Odometry live(s.cam, p), cached(s.cam, p);
  for (const Frame& f : s.frames) {
    const FrameResult a = live.process(f);
    const FrameResult b = cached.processFeatures(extractFeatures(f, s.cam, p));
    CHECK(a.status == b.status);
    CHECK(a.is_keyframe == b.is_keyframe);
    CHECK(a.T_world_cur.matrix() == b.T_world_cur.matrix());
  }
}

TEST_CASE("the local map anchors new keyframes to earlier ones: a return to the start drifts less") {
  const Rendered& s = textured90();
  // There and back: frames 0..89, then 88..0 again, time running on.
  Rendered tb;
  tb.cam = s.cam;
  const int n = static_cast<int>(s.frames.size());
  const int64_t dt = s.frames[1].utime - s.frames[0].utime;
  for (int k = 0; k < 2 * n - 1; ++k) {
    const int i = k < n ? k : 2 * n - 2 - k;
    Frame f = s.frames[i];
    f.seq = static_cast<uint64_t>(k);
    f.utime = s.frames[0].utime + k * dt;
    if (f.depth_utime != 0) f.depth_utime = f.utime + (s.frames[i].depth_utime - s.frames[i].utime);
    tb.frames.push_back(f);
    tb.gt.push_back({f.utime * 1e-6, s.gt[i].T_world_cam});
  }
  VoParams off;
  off.map_keyframes = 0;
  VoParams on = off;
  on.map_keyframes = 10;
  const Run a = runVo(tb, off), b = runVo(tb, on);
  int anchored_off = 0, anchored_on = 0, keyframes = 0;
  for (const FrameResult& r : a.res) anchored_off += r.map_anchors;
  for (const FrameResult& r : b.res) {
    anchored_on += r.map_anchors > 1;  // more than its predecessor
    keyframes += r.is_keyframe;
  }
  const Eigen::Isometry3d T0 = tb.gt[0].T_world_cam.inverse();
  const double end_off = transErr(T0 * tb.gt.back().T_world_cam, a.est.back().T_world_cam);
  const double end_on = transErr(T0 * tb.gt.back().T_world_cam, b.est.back().T_world_cam);
  const double ate_off = computeAte(tb.gt, a.est).rmse_m, ate_on = computeAte(tb.gt, b.est).rmse_m;
  INFO("end-point error without map " << end_off << " m, with " << end_on << " m; ATE " << ate_off << " / " << ate_on
                                      << " m; " << anchored_on << " of " << keyframes << " keyframes anchored to several");
  CHECK(anchored_off == 0);
  CHECK(anchored_on > keyframes / 3);
  // Back at the start within the noise (a few tenths of a millimetre here). Which end point is
  // closer differs between compilers at that level (gcc -O3 0.49 vs 1.05 mm, clang -O1 0.60 vs
  // 0.58 mm); the trajectory as a whole is better with the map under both.
  CHECK(end_on < 0.002);
  CHECK(ate_on < ate_off);
}

TEST_CASE("a deferred keyframe's job run on another thread and handed in gives the inline trajectory bit for bit") {
  const Rendered& s = textured90();
  VoParams p;
  REQUIRE(p.keyframe_delay > 0);
  REQUIRE(p.map_keyframes > 0);
  const int reparam_at = 40;  // new parameters (the same values) while a job may be out: its result is refused
  Odometry inline_odo(s.cam, p), handed(s.cam, p);
  std::future<std::shared_ptr<const Odometry::PreparedKeyframe>> job;
  int jobs = 0, anchored = 0, keyframes = 0;
  for (const Frame& f : s.frames) {
    if (job.valid() && (handed.pendingKeyframeDue() <= f.seq || f.seq % 2 == 0)) handed.provideKeyframe(job.get());
    if (static_cast<int>(f.seq) == reparam_at) {
      inline_odo.setParams(p);
      handed.setParams(p);
    }
    const FrameResult a = inline_odo.process(f);
    const FrameResult b = handed.process(f);
    if (!job.valid()) {
      if (Odometry::KeyframeJob j = handed.keyframeJob()) {
        job = std::async(std::launch::async, std::move(j));
        ++jobs;
      }
    }
    CHECK(a.status == b.status);
    CHECK(a.is_keyframe == b.is_keyframe);
    CHECK(a.map_anchors == b.map_anchors);
    CHECK(a.T_world_cur.matrix() == b.T_world_cur.matrix());
    anchored += b.map_anchors > 0;
    keyframes += b.is_keyframe;
  }
  INFO(jobs << " jobs handed in, " << keyframes << " keyframes, " << anchored << " anchored");
  CHECK(jobs >= 3);
  CHECK(anchored >= 2);
}

TEST_CASE("the first frame's pose is published before its detection, which becomes a job, and the trajectory is unchanged") {
  const Rendered& s = textured90();
  VoParams p;
  REQUIRE(p.keyframe_delay > 0);
  REQUIRE(p.track_flow);
  // Deferred: frame 0 returns at once with the initial pose; its AKAZE is the pending job.
  Odometry deferred(s.cam, p);
  const FrameResult r0 = deferred.process(s.frames[0]);
  CHECK(r0.status == VoStatus::kFirstFrame);
  CHECK(r0.is_keyframe);
  CHECK(r0.T_world_cur.isApprox(Eigen::Isometry3d::Identity()));
  CHECK(deferred.lastDetection() == nullptr);
  CHECK(deferred.pendingKeyframeDue() == s.frames[0].seq + 1);
  Odometry::KeyframeJob job = deferred.keyframeJob();
  REQUIRE(job);
  deferred.provideKeyframe(job());
  // Inline: frame 0 handed in with its detection, as the first keyframe was made before.
  Odometry probe(s.cam, p);
  probe.setParams([&] {
    VoParams q = p;
    q.keyframe_delay = 0;
    return q;
  }());
  probe.process(s.frames[0]);
  REQUIRE(probe.lastDetection() != nullptr);
  const bool floor = p.detect_floor_tau > 0 && p.detect_floor_tau < p.tau_a;
  FrameFeatures f0 = floor ? selectByResponse(*probe.lastDetection(), p.tau_a) : *probe.lastDetection();
  Odometry inline_first(s.cam, p);
  const FrameResult i0 = inline_first.processFeatures(f0);
  CHECK(i0.status == VoStatus::kFirstFrame);
  CHECK(inline_first.pendingKeyframeDue() == 0);
  for (size_t i = 1; i < s.frames.size(); ++i) {
    const FrameResult a = deferred.process(s.frames[i]);
    const FrameResult b = inline_first.process(s.frames[i]);
    INFO("frame " << i);
    REQUIRE(a.status == b.status);
    REQUIRE(a.T_world_cur.matrix() == b.T_world_cur.matrix());
  }
}

TEST_CASE("new parameters that detect the same way keep a keyframe job's detection, with the inline trajectory") {
  const Rendered& s = textured90();
  VoParams p;
  p.detect_floor_tau = 0.0005;  // the on-line tuner's layout: detect at a floor, select by tau_a
  VoParams q = p;
  // The same detection (a keyframe job detects at tau_a, which is unchanged), other RANSAC.
  q.msac_threshold = 1.5 * p.msac_threshold;
  Odometry handed(s.cam, p), inline_odo(s.cam, p);
  int switched_at = -1, jobs = 0;
  for (const Frame& f : s.frames) {
    const FrameResult a = handed.process(f);
    const FrameResult b = inline_odo.process(f);
    INFO("frame " << f.seq);
    REQUIRE(a.status == b.status);
    REQUIRE(a.T_world_cur.matrix() == b.T_world_cur.matrix());
    if (Odometry::KeyframeJob j = handed.keyframeJob()) {
      auto result = j();  // made under p
      ++jobs;
      if (switched_at < 0 && f.seq >= 20) {
        handed.setParams(q);
        inline_odo.setParams(q);
        switched_at = static_cast<int>(f.seq);
      }
      handed.provideKeyframe(result);
    }
  }
  INFO(jobs << " jobs; parameters changed at frame " << switched_at);
  REQUIRE(switched_at >= 0);
  // The job made under p served after the change: no second detection of that keyframe.
  CHECK(handed.detections() == inline_odo.detections());
}

TEST_CASE("AKAZE on a decimated image gives keypoints in full-resolution pixels, near the full-size ones") {
  // 3 does not divide 640: the mapping must use the true ratio of the sizes, not the factor.
  const int d = GENERATE(2, 3);
  const Rendered& s = textured90();
  VoParams full;
  VoParams half = full;
  half.akaze_decimate = d;
  half.tau_a = d == 2 ? 0.0007 : 0.0005;  // a smaller image has fewer and weaker responses
  INFO("akaze_decimate " << d);
  std::string why;
  CHECK_FALSE(sameDetection(full, half, &why));
  CHECK(why.find("akaze_decimate") == 0);
  int near = 0, total = 0;
  for (int i : {0, 30, 60}) {
    const Frame& f = s.frames[i];
    const FrameFeatures a = extractFeatures(f, s.cam, full);
    const FrameFeatures b = extractFeatures(f, s.cam, half);
    REQUIRE(b.size() >= (d == 2 ? 50 : 25));
    REQUIRE(b.grey.size() == f.rgb.size());  // flow still runs at full resolution
    for (int k = 0; k < b.size(); ++k) {
      const cv::KeyPoint& kp = b.keypoints[k];
      CHECK(kp.pt.x >= 0);
      CHECK(kp.pt.y >= 0);
      CHECK(kp.pt.x < f.rgb.cols);
      CHECK(kp.pt.y < f.rgb.rows);
      // The point is the depth at that full-resolution pixel, back-projected.
      const double z = f.depth.at<uint16_t>(cvRound(kp.pt.y), cvRound(kp.pt.x)) / s.cam.depth_scale;
      CHECK(b.points[k].z() == Approx(z).epsilon(1e-9));
      double best = 1e9;
      for (const cv::KeyPoint& q : a.keypoints) best = std::min(best, static_cast<double>(std::hypot(q.pt.x - kp.pt.x, q.pt.y - kp.pt.y)));
      near += best <= (d == 2 ? 2.0 : 3.0);
      ++total;
    }
  }
  INFO(near << " of " << total << " decimated keypoints within " << (d == 2 ? 2 : 3) << " px of a full-size one");
  CHECK(near >= (d == 2 ? 0.5 : 0.4) * total);  // a third-size image localises more coarsely
}

// ---- Hard conditions: dark, depth-less and frozen frames ----

namespace {
// A fronto-parallel wall `z_m` away, in `cam`'s depth units.
cv::Mat wallDepth(const CameraIntrinsics& cam, double z_m) {
  return cv::Mat(cam.height, cam.width, CV_16UC1, cv::Scalar(z_m * cam.depth_scale));
}
cv::Mat dimmed(const cv::Mat& rgb, double gain) {
  cv::Mat out;
  rgb.convertTo(out, -1, gain, 0);
  return out;
}
}  // namespace

TEST_CASE("depth ICP recovers rendered frames' motion from a perturbed prior") {
  const Rendered& s = textured90();
  const DepthIcpOptions o;
  double sum = 0, worst = 0, worst_deg = 0;
  int n = 0;
  const Eigen::Isometry3d off = motion(1.0, -0.8, Eigen::Vector3d(0.01, -0.008, 0.012));  // 1.8 cm, 1.3 deg
  for (int k = 10; k < 90; k += 5) {
    const int ref = k - 3;
    const DepthPyramid pr = buildDepthPyramid(s.frames[ref].depth, s.cam, o), pc = buildDepthPyramid(s.frames[k].depth, s.cam, o);
    const Eigen::Isometry3d truth = s.gt[ref].T_world_cam.inverse() * s.gt[k].T_world_cam;
    const DepthIcpResult r = depthIcp(pr, pc, truth * off, o);
    INFO("frame " << k << ": " << r.why << ", pairs " << r.pairs << ", weak " << r.weak_directions);
    REQUIRE(r.ok);
    CHECK(r.weak_directions == 0);
    const double e = transErr(r.T_ref_cur, truth);
    sum += e;
    worst = std::max(worst, e);
    worst_deg = std::max(worst_deg, angleDeg(r.T_ref_cur, truth));
    ++n;
  }
  INFO("mean " << sum / n << " m, worst " << worst << " m, " << worst_deg << " deg; prior " << transErr(off, Eigen::Isometry3d::Identity()) << " m");
  CHECK(sum / n < 0.004);
  CHECK(worst < 0.012);
  CHECK(worst_deg < 0.3);
}

TEST_CASE("depth ICP on a bare wall leaves the three directions the wall does not fix to the prior") {
  const Rendered& s = textured90();
  const DepthIcpOptions o;
  const DepthPyramid ref = buildDepthPyramid(wallDepth(s.cam, 2.0), s.cam, o);
  const DepthPyramid cur = buildDepthPyramid(wallDepth(s.cam, 1.95), s.cam, o);  // 5 cm closer
  Eigen::Isometry3d prior = Eigen::Isometry3d::Identity();
  prior.translation() = Eigen::Vector3d(0.03, -0.02, 0.0);  // sideways: the wall cannot tell
  const DepthIcpResult r = depthIcp(ref, cur, prior, o);
  INFO(r.why << " weak axes: " << weakAxesString(r.weak_axes));
  REQUIRE(r.ok);
  CHECK(r.weak_directions == 3);
  CHECK(weakAxesString(r.weak_axes) == "tx ty rz");
  CHECK(std::abs(r.T_ref_cur.translation().z() - 0.05) < 1e-3);  // the normal's direction is measured
  CHECK((r.T_ref_cur.translation().head<2>() - prior.translation().head<2>()).norm() < 1e-9);  // the rest is the prior's
}

TEST_CASE("normaliseContrast stretches a dim image and leaves a normal one untouched") {
  const Rendered& s = textured90();
  cv::Mat grey;
  cv::cvtColor(s.frames[0].rgb, grey, cv::COLOR_BGR2GRAY);
  const double full = greyContrast(grey);
  REQUIRE(full >= 100);
  cv::Mat same = grey;
  CHECK(normaliseContrast(&same, 100) == 1.0);
  CHECK(same.data == grey.data);  // not even copied
  cv::Mat dim = dimmed(grey, 0.15);
  const double c = greyContrast(dim);
  CHECK(c < 0.2 * full);
  const double gain = normaliseContrast(&dim, 100);
  CHECK(gain > 1.0);
  CHECK(gain <= kMaxContrastGain);
  CHECK(greyContrast(dim) >= std::min(100.0, kMaxContrastGain * c) - 2);
  cv::Mat black(grey.size(), CV_8UC1, cv::Scalar(0));
  CHECK(normaliseContrast(&black, 100) == kMaxContrastGain);  // bounded: nothing to stretch
  CHECK(cv::countNonZero(black) == 0);
}

TEST_CASE("a dimmed segment keeps its keypoints with contrast normalisation and loses them without") {
  const Rendered& s = textured90();
  auto dim = [](Frame& f) {
    if (f.seq >= 20 && f.seq < 70) f.rgb = dimmed(f.rgb, 0.12);
  };
  VoParams p;
  p.depth_icp = 0;  // the image alone
  const Run with = runVo(s, p, dim);
  p.grey_min_contrast = 0;
  const Run without = runVo(s, p, dim);
  auto failed = [](const Run& r) {
    int n = 0;
    for (const FrameResult& x : r.res) n += x.status != VoStatus::kSuccess && x.status != VoStatus::kFirstFrame;
    return n;
  };
  const double ate_with = computeAte(s.gt, with.est).rmse_m, ate_without = computeAte(s.gt, without.est).rmse_m;
  INFO("failed " << failed(with) << " vs " << failed(without) << ", ATE " << ate_with << " vs " << ate_without);
  CHECK(failed(with) == 0);
  CHECK(ate_with < 0.01);
  CHECK(failed(without) > 10);
  CHECK(ate_with < ate_without);
}

TEST_CASE("keyframe method carries black frames on depth ICP and depth-less frames on PnP") {
  const Rendered& s = textured90();
  VoParams p;
  const Run clean = runVo(s, p);
  const double ate_clean = computeAte(s.gt, clean.est).rmse_m;
  SECTION("colour black, depth kept: the depth gives the motion") {
    const Run run = runVo(s, p, [](Frame& f) {
      if (f.seq >= 30 && f.seq < 50) f.rgb = cv::Mat(f.rgb.size(), f.rgb.type(), cv::Scalar::all(0));
    });
    for (int k = 30; k < 50; ++k) {
      INFO("frame " << k << ": " << toString(run.res[k].status) << " " << run.res[k].reason);
      CHECK(run.res[k].status == VoStatus::kSuccess);
      CHECK(run.res[k].motion_source == MotionSource::kDepth);
    }
    const double ate = computeAte(s.gt, run.est).rmse_m;
    INFO("ATE " << ate << " m, clean " << ate_clean << " m");
    CHECK(ate < 0.012);
    p.depth_icp = 0;
    const Run off = runVo(s, p, [](Frame& f) {
      if (f.seq >= 30 && f.seq < 50) f.rgb = cv::Mat(f.rgb.size(), f.rgb.type(), cv::Scalar::all(0));
    });
    CHECK(off.res[40].status != VoStatus::kSuccess);
    CHECK(computeAte(s.gt, off.est).rmse_m > ate);
  }
  SECTION("depth zero, colour kept: the keyframe's points in the image give the motion") {
    const Run run = runVo(s, p, [](Frame& f) {
      if (f.seq >= 30 && f.seq < 50) f.depth = cv::Mat(f.depth.size(), f.depth.type(), cv::Scalar::all(0));
    });
    int by_image = 0;
    for (int k = 30; k < 50; ++k) {
      INFO("frame " << k << ": " << toString(run.res[k].status) << " " << run.res[k].reason);
      by_image += run.res[k].status == VoStatus::kSuccess && run.res[k].motion_source == MotionSource::kImage;
    }
    CHECK(by_image >= 15);
    const double ate = computeAte(s.gt, run.est).rmse_m;
    INFO("ATE " << ate << " m, clean " << ate_clean << " m");
    CHECK(ate < 0.015);
    CHECK(run.res[55].status == VoStatus::kSuccess);
  }
}

TEST_CASE("repeated frames are flagged, hold the pose, and the motion after them is accepted") {
  const Rendered& s = textured90();
  VoParams p;
  // Frames 30-44 are frame 29's images again (a frozen driver), with their own stamps.
  const Run run = runVo(s, p, [&s](Frame& f) {
    if (f.seq >= 30 && f.seq < 45) {
      f.rgb = s.frames[29].rgb;
      f.depth = s.frames[29].depth;
    }
  });
  for (int k = 30; k < 45; ++k) {
    INFO("frame " << k << ": " << run.res[k].reason);
    CHECK(run.res[k].status == VoStatus::kRepeatedFrame);
    CHECK(run.est[k].T_world_cam.matrix() == run.est[29].T_world_cam.matrix());
  }
  // After the freeze the camera has moved on by 16 frames' motion: the first real frame is
  // tracked, and its pose is right.
  const Eigen::Isometry3d T0 = s.gt[0].T_world_cam.inverse();
  INFO("frame 45: " << toString(run.res[45].status) << " " << run.res[45].reason);
  CHECK(run.res[45].status == VoStatus::kSuccess);
  CHECK(transErr(T0 * s.gt[45].T_world_cam, run.est[45].T_world_cam) < 0.01);
  // The same frames processed twice in a row by a fresh odometry are not "repeated" the first time.
  CHECK(run.res[29].status == VoStatus::kSuccess);
}

TEST_CASE("the motion prior extrapolates failed frames for max_extrapolation_s, then holds") {
  const Rendered& s = textured90();
  VoParams p;
  p.depth_icp = 0;
  auto blackout = [](Frame& f) {
    if (f.seq >= 30 && f.seq < 60) {
      f.rgb = cv::Mat(f.rgb.size(), f.rgb.type(), cv::Scalar::all(0));
      f.depth = cv::Mat(f.depth.size(), f.depth.type(), cv::Scalar::all(0));
    }
  };
  const Run run = runVo(s, p, blackout);
  const double dt = (s.frames[30].utime - s.frames[29].utime) * 1e-6;
  const int allowed = static_cast<int>(std::floor(p.max_extrapolation_s / dt + 1e-9));
  REQUIRE(allowed + 31 < 60);
  // Moving through the first max_extrapolation_s, still after it.
  CHECK(transErr(run.est[30].T_world_cam, run.est[29].T_world_cam) > 1e-6);
  for (int k = 31 + allowed; k < 60; ++k) CHECK(run.est[k].T_world_cam.matrix() == run.est[30 + allowed].T_world_cam.matrix());
  // Where the light comes back the view re-registers with its keyframe and the pose is right.
  const Eigen::Isometry3d T0 = s.gt[0].T_world_cam.inverse();
  int back = 60;
  while (back < 70 && run.res[back].status != VoStatus::kSuccess) ++back;
  INFO("first tracked frame after the blackout: " << back);
  CHECK(back < 63);
  CHECK(transErr(T0 * s.gt[75].T_world_cam, run.est[75].T_world_cam) < 0.02);
}

TEST_CASE("the paper method is untouched by the hard-condition fallbacks") {
  const Rendered& s = textured90();
  VoParams p = namedParams("manual");
  const Run a = runVo(s, p, 40);
  p.depth_icp = 0;
  p.grey_min_contrast = 0;
  const Run b = runVo(s, p, 40);
  for (size_t i = 0; i < a.est.size(); ++i) CHECK(a.est[i].T_world_cam.matrix() == b.est[i].T_world_cam.matrix());
  CHECK(a.res[40].status != VoStatus::kSuccess);
}
