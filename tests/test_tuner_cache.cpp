// The fast-evaluation shortcut: cached features + distance tables reproduce a full VO re-run.
#include "test_support.hpp"

#include "core/metrics.hpp"
#include "tuner/eval_cache.hpp"
#include "tuner/objective.hpp"

#include <opencv2/core.hpp>

#include <cmath>
#include <random>

using namespace rgbdvo;

namespace {

// First `n` frames of a TUM folder, loaded once per test binary.
std::shared_ptr<const Sequence> loadPrefix(const std::string& dir, size_t n) {
  Sequence s = loadTumSequence(dir);
  if (s.frames.size() > n) {
    s.frames.resize(n);
    s.bad_reason.resize(n);
  }
  return std::make_shared<const Sequence>(std::move(s));
}

bool sameKeypoints(const FrameFeatures& a, const FrameFeatures& b) {
  if (a.size() != b.size()) return false;
  for (int i = 0; i < a.size(); ++i)
    if (a.keypoints[i].pt != b.keypoints[i].pt || a.keypoints[i].response != b.keypoints[i].response) return false;
  return true;
}

constexpr double kTauLo = 1e-4;  // the tuner's default lower tau_A bound

}  // namespace

// AKAZE's non-maximum suppression in OpenCV 4.6 is order-dependent: a candidate is compared
// with the first overlapping keypoint found, so a weak keypoint present only at the low
// threshold can shield a stronger one from the point that suppresses it in a direct detection.
// Measured on fr1_xyz: the selection then holds one extra keypoint (about 1 in 800) in roughly
// half the frames; descriptors, angles and order of the common keypoints are identical. One
// extra match shifts the RANSAC draws (they index the match list), so a trajectory diverges
// from the first such frame the way a different VO seed would make it diverge. Hence:
//  (1) exactness per frame: wherever the reference and current keypoint sets agree, the cached
//      frame gives bit for bit the full run's matches, loop survivors and T_ref_cur;
//  (2) tolerance per trajectory: |ATE_cached - ATE_full| <= max(3 mm, the full run's
//      seed-to-seed range over three VO seeds), i.e. no larger than the noise CRN controls.
TEST_CASE("Cached evaluation equals a full re-run: bit for bit per frame where keypoint sets agree, ATE within seed noise",
          "[cache][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  cv::setNumThreads(1);
  auto seq = loadPrefix(dir, 40);
  // The paper's method: each frame's estimate depends only on its pair, so agreement is checked
  // per frame. (The keyframe method carries a motion prior from frame to frame; its own test
  // compares whole trajectories.)
  const VoParams paper = namedParams("manual");
  SequenceCache cache(seq, paper, kTauLo);

  std::vector<VoParams> thetas{namedParams("manual"), namedParams("op1"), namedParams("op2")};
  std::mt19937_64 rng(7);
  SearchSpace space(thetaNames(), {0.001, 0.05, 0.001, 0.05, kTauLo}, {0.2, 0.99, 0.2, 0.99, 0.01});
  for (int k = 0; k < 3; ++k) {
    Eigen::VectorXd x(5);
    for (int d = 0; d < 5; ++d) x[d] = std::uniform_real_distribution<double>(0, 1)(rng);
    thetas.push_back(space.apply(paper, x));
  }
  int frames_compared = 0, frames_differing = 0, exact_frames = 0, tracked_pairs = 0;
  for (size_t t = 0; t < thetas.size(); ++t) {
    const VoParams& p = thetas[t];
    CAPTURE(t, p.tau_a, p.d_e1_m, p.gamma_o1, p.d_e2_m, p.gamma_o2);
    std::vector<char> agree(cache.frames(), 0);
    for (int i = 0; i < cache.frames(); ++i) {
      const FrameFeatures direct = extractFeatures(seq->frames[i], seq->cam, p);
      const FrameFeatures sel = selectByResponse(*cache.features(i), p.tau_a);
      ++frames_compared;
      agree[i] = sameKeypoints(direct, sel);
      if (!agree[i]) {
        ++frames_differing;
        CHECK(std::abs(direct.size() - sel.size()) <= 0.01 * direct.size() + 2);
      }
    }
    const VoRun full = runFull(*seq, p, true);
    const VoRun fast = cache.run(p, true);
    REQUIRE(full.frames.size() == fast.frames.size());
    for (size_t i = 1; i < full.frames.size(); ++i) {
      const FrameResult &a = full.frames[i], &b = fast.frames[i];
      if (a.status != VoStatus::kSuccess || b.status != VoStatus::kSuccess || a.ref_seq != b.ref_seq) continue;
      ++tracked_pairs;
      if (!agree[i] || !agree[a.ref_seq]) continue;
      CAPTURE(i);
      ++exact_frames;  // (n_detected, counted before the depth check, may still differ by the NMS extra)
      CHECK(a.n_with_depth == b.n_with_depth);
      CHECK(a.n_matched == b.n_matched);
      CHECK(a.n_loop1 == b.n_loop1);
      CHECK(a.n_loop2 == b.n_loop2);
      CHECK(a.T_ref_cur.matrix() == b.T_ref_cur.matrix());  // exact, not approximate
    }
    const double a_full = computeAte(seq->gt, full.est).rmse_m, a_fast = computeAte(seq->gt, fast.est).rmse_m;
    double lo = a_full, hi = a_full;
    for (uint64_t s : {2, 3}) {
      VoParams q = p;
      q.seed = s;
      const double a = computeAte(seq->gt, runFull(*seq, q).est).rmse_m;
      lo = std::min(lo, a);
      hi = std::max(hi, a);
    }
    WARN("theta " << t << ": ATE full " << a_full << " m (seeds 1-3: " << lo << " .. " << hi << "), cached " << a_fast);
    CHECK(std::abs(a_full - a_fast) <= std::max(0.003, hi - lo));
  }
  WARN("keypoint sets differed in " << frames_differing << " of " << frames_compared << " frame x theta cases; "
                                    << exact_frames << " of " << tracked_pairs << " tracked frames compared bit for bit");
  CHECK(frames_differing <= frames_compared * 3 / 4);
  CHECK(exact_frames >= 10);  // the exact comparison really happened
}

TEST_CASE("A failed frame makes the odometry match against an older reference: lazy tables cover it", "[cache][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  cv::setNumThreads(1);
  // Blank the depth of frames 5 and 6 (no keypoints with depth: the frames fail) so that
  // frame 7 is matched against frame 4.
  Sequence s = *loadPrefix(dir, 12);
  for (int i : {5, 6}) s.frames[i].depth.setTo(0);
  auto seq = std::make_shared<const Sequence>(std::move(s));
  SequenceCache cache(seq, namedParams("manual"), kTauLo);
  VoParams p = namedParams("op2");
  const VoRun full = runFull(*seq, p, true), fast = cache.run(p, true);
  REQUIRE(full.frames.size() == fast.frames.size());
  CHECK(fast.frames[5].status == VoStatus::kInsufficientFeatures);
  CHECK(full.frames[5].status == VoStatus::kInsufficientFeatures);
  CHECK(fast.frames[7].ref_seq == 4);
  CHECK(full.frames[7].ref_seq == 4);
  CHECK(fast.frames[7].status == VoStatus::kSuccess);
  CHECK(cache.stats().lazy_tables >= 1);
  // The lazily built (4, 7) table gives the brute-force matches on the selected subsets.
  const FrameFeatures r = selectByResponse(*cache.features(4), p.tau_a), c = selectByResponse(*cache.features(7), p.tau_a);
  const auto got = cache.match(r, c, p.max_hamming), want = crossCheckMatch(r, c, p.max_hamming);
  REQUIRE(got.size() == want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    CHECK(got[i].prev == want[i].prev);
    CHECK(got[i].cur == want[i].cur);
    CHECK(got[i].distance == want[i].distance);
  }
}

TEST_CASE("Objective: common random numbers, seed averaging, fallback and failure handling", "[objective][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  cv::setNumThreads(1);
  auto seq = loadPrefix(dir, 30);
  auto cache = std::make_shared<const SequenceCache>(seq, namedParams("manual"), kTauLo);
  const VoParams p = namedParams("op2");

  SECTION("same parameters, same seeds: same fitness; the seed matters") {
    ObjectiveOptions o;
    o.vo_seeds = {1, 2, 3};
    VoObjective obj({cache}, o);
    const ObjectiveResult a = obj.evaluate(p), b = obj.evaluate(p);
    CHECK(a.fitness == b.fitness);
    CHECK(a.cached);
    REQUIRE(a.per_run.size() == 3u);
    const std::vector<double> spread = obj.seedSpread(p, {1, 2, 3});
    CHECK(spread == a.per_run);
    CHECK(a.fitness == Approx((spread[0] + spread[1] + spread[2]) / 3));
    CHECK((spread[0] != spread[1] || spread[1] != spread[2]));
  }
  SECTION("RPE objective is finite and differs from ATE") {
    ObjectiveOptions o;
    o.metric = Metric::kRpe;
    o.rpe_delta_frames = 1;
    const double rpe = VoObjective({cache}, o).evaluate(p).fitness;
    o.metric = Metric::kAte;
    const double ate = VoObjective({cache}, o).evaluate(p).fitness;
    CHECK(std::isfinite(rpe));
    CHECK(rpe > 0);
    CHECK(rpe != ate);
  }
  SECTION("a parameter the cache cannot serve is evaluated by a full re-run") {
    VoParams q = p;
    q.akaze_octaves = 3;
    std::string why;
    CHECK_FALSE(cache->compatible(q, &why));
    CHECK_THAT(why, Catch::Contains("akaze_octaves"));
    VoObjective obj({cache}, ObjectiveOptions{});
    const ObjectiveResult r = obj.evaluate(q);
    CHECK_FALSE(r.cached);
    CHECK(r.fitness == obj.score(seq->gt, runFull(*seq, q).est));
    VoParams low = p;
    low.tau_a = kTauLo / 2;
    CHECK_FALSE(cache->compatible(low));
  }
  SECTION("a run that cannot be scored gives +inf and says why, never throws") {
    Sequence shifted = *seq;
    for (auto& g : shifted.gt) g.t_s += 1000;  // no ground truth near any frame
    auto c2 = std::make_shared<const SequenceCache>(std::make_shared<const Sequence>(std::move(shifted)), namedParams("manual"), kTauLo);
    VoObjective obj({cache, c2}, ObjectiveOptions{});
    const ObjectiveResult r = obj.evaluate(p);
    CHECK(std::isinf(r.fitness));
    CHECK(std::isfinite(r.per_run[0]));
    CHECK(std::isinf(r.per_run[1]));
    CHECK_THAT(r.error, Catch::Contains("tum_fr1_xyz"));
    // Through the optimizer's function form the failure becomes an exception with the reason.
    SearchSpace space = SearchSpace::strategy("tau_a");
    auto fn = makeVoFitness(obj, space, p);
    CHECK_THROWS_WITH(fn(Eigen::VectorXd::Constant(1, 0.5)), Catch::Contains("VO seed 1"));
  }
}

TEST_CASE("A cache built from already extracted features (the on-line window) equals one built from frames",
          "[cache][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  cv::setNumThreads(1);
  auto seq = loadPrefix(dir, 10);
  SequenceCache from_frames(seq, namedParams("manual"), kTauLo);
  std::vector<std::optional<FrameFeatures>> feats;
  Sequence meta = *seq;
  for (int i = 0; i < from_frames.frames(); ++i) {
    feats.emplace_back(*from_frames.features(i));
    meta.frames[i].rgb.release();  // the window keeps features, not images
    meta.frames[i].depth.release();
  }
  SequenceCache from_feats(std::make_shared<const Sequence>(std::move(meta)), std::move(feats), namedParams("manual"), kTauLo);
  const VoParams p = namedParams("op1");
  const VoRun a = from_frames.run(p), b = from_feats.run(p);
  REQUIRE(a.est.size() == b.est.size());
  for (size_t i = 0; i < a.est.size(); ++i) CHECK(a.est[i].T_world_cam.matrix() == b.est[i].T_world_cam.matrix());
  CHECK(from_feats.stats().tables == from_frames.stats().tables);
  std::vector<std::optional<FrameFeatures>> short_list(3);
  CHECK_THROWS_AS(SequenceCache(seq, std::move(short_list), namedParams("manual"), kTauLo), std::invalid_argument);
}

TEST_CASE("The keyframe method is served by the cache: non-consecutive (keyframe, frame) tables built on demand, ATE as a full run's",
          "[cache][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  cv::setNumThreads(1);
  auto seq = loadPrefix(dir, 30);
  // Descriptor matching on every frame: the tables are what this test is about (with optical-flow
  // tracking, the default, only frames that are detected are matched).
  VoParams kf = namedParams("keyframe");
  kf.track_flow = 0;
  REQUIRE(kf.vo_method() == VoMethod::kKeyframe);
  SequenceCache cache(seq, kf, kTauLo);
  const int upfront = cache.stats().tables;
  REQUIRE(cache.compatible(kf));
  ObjectiveOptions o;
  std::vector<double> full;
  for (uint64_t s : {1, 2, 3}) {
    VoParams q = kf;
    q.seed = s;
    full.push_back(computeAte(seq->gt, runFull(*seq, q).est, o.max_dt_s).rmse_m);
  }
  const double range = *std::max_element(full.begin(), full.end()) - *std::min_element(full.begin(), full.end());
  const VoRun cached = cache.run(kf, true);
  const double ate = computeAte(seq->gt, cached.est, o.max_dt_s).rmse_m;
  CAPTURE(full[0], ate, range);
  CHECK(std::abs(ate - full[0]) <= std::max(0.003, range));
  // Frames matched against an older keyframe: their tables were built lazily.
  int older = 0;
  for (const auto& f : cached.frames)
    if (f.status == VoStatus::kSuccess && f.ref_seq + 1 < f.seq) ++older;
  CHECK(older > 0);
  CHECK(cache.stats().lazy_tables >= 1);
  CHECK(cache.stats().tables > upfront);
}

TEST_CASE("Keyframe replays share AKAZE through the DetectionMemo: bit for bit at the memo's tau_a, ATE close above it, each frame detected once",
          "[cache][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  cv::setNumThreads(1);
  auto seq = loadPrefix(dir, 40);
  const VoParams kf = namedParams("keyframe");
  REQUIRE(kf.vo_method() == VoMethod::kKeyframe);
  // A plain run and a replay without the memo agree bit for bit (replayRun is rgbdvo run).
  const VoRun plain = runFull(*seq, kf);
  const VoRun replay = replayRun(*seq, kf);
  REQUIRE(plain.est.size() == replay.est.size());
  for (size_t i = 0; i < plain.est.size(); ++i) CHECK(plain.est[i].T_world_cam.matrix() == replay.est[i].T_world_cam.matrix());
  // The memo at the candidate's own tau_a: the same detections, the same trajectory.
  const DetectionMemo same(seq, kf, kf.tau_a);
  ReplayOptions ro;
  ro.memo = &same;
  const VoRun a = replayRun(*seq, kf, false, nullptr, ro);
  REQUIRE(a.est.size() == plain.est.size());
  for (size_t i = 0; i < a.est.size(); ++i) CHECK(a.est[i].T_world_cam.matrix() == plain.est[i].T_world_cam.matrix());
  CHECK(same.served() > 0);
  const int detected = same.detected();
  CHECK(detected > 0);
  CHECK(detected <= same.served());
  // A second candidate (other keyframe rule) detects nothing new on the frames the first detected.
  VoParams kf2 = kf;
  kf2.kf_min_inliers = 2 * kf.kf_min_inliers;
  const int served1 = same.served();
  replayRun(*seq, kf2, false, nullptr, ro);
  CHECK(same.served() > served1);
  CHECK(same.detected() <= static_cast<int>(seq->frames.size()));
  CHECK(same.detected() < same.served());
  // From a lower floor (selection by response): close to the plain run, not bit for bit.
  const DetectionMemo low(seq, kf, 0.5 * kf.tau_a);
  ro.memo = &low;
  ObjectiveOptions o;
  const double e_plain = computeAte(seq->gt, plain.est, o.max_dt_s).rmse_m;
  const double e_low = computeAte(seq->gt, replayRun(*seq, kf, false, nullptr, ro).est, o.max_dt_s).rmse_m;
  CAPTURE(e_plain, e_low);
  CHECK(std::abs(e_low - e_plain) <= std::max(0.003, 0.25 * e_plain));
  // Another AKAZE knob: the memo does not serve it (detected directly).
  VoParams other = kf;
  other.akaze_octaves = kf.akaze_octaves + 1;
  CHECK_FALSE(low.serves(other));
  CHECK(low.serves(kf));
}

TEST_CASE("The frame budget: a set that makes every frame a keyframe is infeasible or penalised under a budget the default keeps",
          "[cache][data]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  cv::setNumThreads(1);
  auto seq = loadPrefix(dir, 40);
  SequenceCache cache(seq, std::vector<std::optional<FrameFeatures>>(seq->frames.size()), namedParams("keyframe"), kTauLo);
  const VoParams def = namedParams("keyframe");
  VoParams every = def;
  every.kf_min_inliers = 5000;  // more inliers than any frame has: every frame becomes a keyframe
  ObjectiveOptions o;
  // Fixed model costs (inputs of the model, not measurements): the test is about the rule.
  o.budget.costs.point_us = 10;
  o.budget.costs.detect_ms = 30;
  o.budget.costs.anchor_ms = 5;
  o.budget.enabled = false;
  const RunScore d0 = scoreRun(cache, def, 1, o), e0 = scoreRun(cache, every, 1, o);
  REQUIRE(std::isfinite(d0.value));
  REQUIRE(std::isfinite(e0.value));
  CAPTURE(d0.frame_ms, e0.frame_ms);
  REQUIRE(d0.frame_ms > 0);
  REQUIRE(e0.frame_ms > d0.frame_ms);
  // A budget between the two: the default keeps it, the every-keyframe set does not.
  o.budget.enabled = true;
  o.budget.budget_ms = 0.5 * (d0.frame_ms + e0.frame_ms);
  o.budget.mode = BudgetMode::kInfeasible;
  const RunScore d1 = scoreRun(cache, def, 1, o), e1 = scoreRun(cache, every, 1, o);
  CHECK(d1.value == d0.value);
  CHECK_FALSE(std::isfinite(e1.value));
  CHECK_THAT(e1.error, Catch::Contains("budget"));
  o.budget.mode = BudgetMode::kPenalty;
  const RunScore d2 = scoreRun(cache, def, 1, o), e2 = scoreRun(cache, every, 1, o);
  CHECK(d2.value == d0.value);
  REQUIRE(std::isfinite(e2.value));
  CHECK(e2.error_m == e0.value);
  CHECK(e2.value > e2.error_m);
  CHECK(e2.frame_ms == e0.frame_ms);
  CHECK_THROWS_AS(parseBudgetMode("soft"), std::invalid_argument);
}
