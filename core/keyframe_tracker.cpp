// The keyframe method's per-frame tracking (trackKeyframe) and its fallbacks (depth ICP, PnP).
#include "core/odometry.hpp"

#include "core/depth_icp.hpp"
#include "core/robust_motion.hpp"

#include <chrono>
#include <cstring>
#include <sstream>

namespace rgbdvo {

namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
}  // namespace

struct Odometry::DepthEstimate {
  bool ok = false;
  DepthIcpResult icp;
  Eigen::Isometry3d T_world = Eigen::Isometry3d::Identity();
  std::shared_ptr<const DepthPyramid> cur_pyramid;
};

namespace {
// Depth ICP settings of the keyframe method's fallback (core/depth_icp.hpp), from its parameters.
DepthIcpOptions depthIcpOptions(const VoParams& p) {
  DepthIcpOptions o;
  o.min_depth_m = p.min_depth_m;
  o.max_depth_m = p.max_depth_m;
  return o;
}
// A depth-only estimate leaving more directions to the prior than this fails the frame.
constexpr int kMaxWeakDirections = 3;
// A depth-only frame becomes the depth reference when its overlap with the current one falls
// below this fraction, or the reference is this many frames old.
constexpr double kDepthRefMinOverlap = 0.6;
constexpr uint64_t kDepthRefMaxAge = 15;

bool sameImage(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty() || a.size() != b.size() || a.type() != b.type()) return false;
  if (a.data == b.data) return true;
  const size_t row = a.cols * a.elemSize();
  for (int v = 0; v < a.rows; ++v)
    if (std::memcmp(a.ptr(v), b.ptr(v), row) != 0) return false;
  return true;
}
}  // namespace

bool Odometry::repeatsLastFrame(const FrameFeatures& cur) const {
  return last_seq_ < cur.seq && sameImage(cur.depth, last_depth_) && sameImage(cur.grey, last_grey_);
}

Odometry::DepthEstimate Odometry::estimateDepth(const FrameFeatures& cur, const Eigen::Isometry3d& T_world_pred) const {
  DepthEstimate d;
  if (!depth_ref_ || cur.depth.empty()) {
    d.icp.why = "depth ICP: no reference depth";
    return d;
  }
  const DepthIcpOptions o = depthIcpOptions(params_);
  if (!depth_ref_->pyramid) depth_ref_->pyramid = std::make_shared<const DepthPyramid>(buildDepthPyramid(depth_ref_->depth, cam_, o));
  d.cur_pyramid = std::make_shared<const DepthPyramid>(buildDepthPyramid(cur.depth, cam_, o));
  d.icp = depthIcp(*depth_ref_->pyramid, *d.cur_pyramid, depth_ref_->T_world.inverse() * T_world_pred, o);
  d.T_world = orthonormalised(depth_ref_->T_world * d.icp.T_ref_cur);
  if (d.icp.ok && d.icp.weak_directions > kMaxWeakDirections) {
    d.icp.ok = false;
    d.icp.why = "depth ICP: " + std::to_string(d.icp.weak_directions) + " of 6 directions unconstrained (" +
                weakAxesString(d.icp.weak_axes) + ")";
  }
  d.ok = d.icp.ok;
  return d;
}

FrameResult Odometry::trackKeyframe(FrameFeatures cur, FrameResult r, const Frame* frame) {
  const VoParams& p = params_;
  // `cur` may hold only the frame's images (optical-flow frames from process()); detection then
  // runs here, only when the frame needs keypoints of its own.
  auto ensureDetected = [&]() {
    if (cur.has_detection || !frame) return;
    FrameFeatures d = detect(*frame);
    r.times.detect += d.detect_ms;
    r.times.depth += d.depth_ms;
    cur = std::move(d);
  };

  // A frozen driver repeats its last images: no new measurement. The pose is held and the
  // tracking state (last tracked frame, its time, the velocity) left as it was, so that the
  // motion after the freeze is judged over the time it really took.
  if (repeatsLastFrame(cur)) {
    r.status = VoStatus::kRepeatedFrame;
    r.reason = "images identical to frame " + std::to_string(last_seq_) + "'s (a frozen camera driver?): pose held";
    r.T_world_cur = T_world_last_;
    r.ref_seq = kf_ ? kf_->f.seq : last_seq_;
    if (kf_) r.T_ref_cur = kf_->T_world.inverse() * T_world_last_;
    return r;
  }
  last_grey_ = cur.grey;
  last_depth_ = cur.depth;
  last_seq_ = cur.seq;
  const cv::Mat cur_depth = cur.depth;

  // Constant-velocity prediction of this frame's pose from the last pose, extrapolated through
  // failed frames for at most max_extrapolation_s after the last tracked one, then held.
  const bool have_velocity = p.motion_prior && velocity_dt_us_ > 0 && last_utime_ > 0;
  Eigen::Isometry3d T_world_pred = T_world_last_;
  if (have_velocity) {
    double s = static_cast<double>(cur.utime - last_utime_) / static_cast<double>(velocity_dt_us_);
    if (!(s > 0)) s = 1.0;  // timestamps not increasing: assume one frame interval
    s = std::min(s, 4.0);
    if (p.max_extrapolation_s > 0 && prev_utime_ > 0 && last_utime_ > prev_utime_) {
      const double done = static_cast<double>(last_utime_ - prev_utime_) / static_cast<double>(velocity_dt_us_);
      const double allowed = 1e6 * p.max_extrapolation_s / static_cast<double>(velocity_dt_us_);
      s = std::clamp(allowed - done, 0.0, s);
    }
    T_world_pred = T_world_last_ * scaleMotion(velocity_, s);
  }
  const int64_t last_frame_utime = last_utime_;
  last_utime_ = cur.utime;

  auto makeReference = [&](FrameFeatures f, const Eigen::Isometry3d& T_world, std::vector<Eigen::Matrix3d> cov,
                           std::vector<cv::Mat> pyramid) {
    Reference k;
    k.f = std::move(f);
    k.T_world = T_world;
    k.cov = std::move(cov);
    k.pyramid = std::move(pyramid);
    if (k.cov.empty()) k.cov = covariances(k.f);
    return k;
  };

  if (pending_ && cur.seq >= pending_->due_seq) adoptDueKeyframe(&r, &T_world_pred);

  if (!kf_ && !pending_ && !cur.has_detection && frame && p.track_flow && p.keyframe_delay > 0 && !matcher_) {
    // The first frame's pose is the initial pose whatever its keypoints, so it is published now;
    // its detection, which makes it the first keyframe, becomes a job due at the next frame
    // (keyframeJob()). A view without enough keypoints is found out then, and the next frame
    // is tried the same way.
    Pending pk;
    pk.f = std::move(cur);
    pk.frame = *frame;
    pk.T_world = T_world_ref_;
    pk.due_seq = r.seq + 1;
    pk.params_version = params_version_;
    pending_ = std::move(pk);
    provided_.reset();
    r.is_keyframe = true;
    r.T_world_cur = T_world_ref_;
    if (!no_first_keyframe_why_.empty()) {
      // An earlier candidate was refused: this frame is the next one, but it has no reference
      // and no motion estimate, a failure like the paper method's first frames without keypoints.
      r.status = VoStatus::kInsufficientFeatures;
      r.reason = no_first_keyframe_why_;
      return r;
    }
    r.status = VoStatus::kFirstFrame;
    r.ref_seq = r.seq;
    return r;
  }

  if (!kf_) {
    ensureDetected();
    r.n_detected = cur.n_detected;
    r.n_with_depth = cur.size();
    r.T_world_cur = T_world_ref_;  // the initial pose
    if (cur.size() < p.min_inliers) {
      r.status = VoStatus::kInsufficientFeatures;
      r.reason = std::to_string(cur.size()) + " keypoints with depth, need " + std::to_string(p.min_inliers) + " for a keyframe";
      return r;
    }
    r.status = VoStatus::kFirstFrame;
    r.ref_seq = cur.seq;
    r.is_keyframe = true;
    kf_ = makeReference(std::move(cur), T_world_ref_, {}, {});
    startAtFirstKeyframe();
    return r;
  }
  r.ref_seq = kf_->f.seq;
  std::mt19937_64 rng(frameSeed(p.seed, cur.seq));
  auto priorFrom = [&](const Reference& ref) { return Eigen::Isometry3d(ref.T_world.inverse() * T_world_pred); };
  const bool resync = cam_.rolling_shutter_ms > 0 || (p.depth_sync && cur.depth_utime != 0);

  // The features the motion is estimated from: tracked by optical flow, or detected and matched.
  FrameFeatures tracked;
  std::vector<std::pair<int, cv::Point2f>> tracks2d;
  std::vector<Eigen::Vector3d> tracked_raw;
  std::vector<cv::Mat> cur_pyramid;
  Estimate e;
  const Reference* used = &*kf_;
  bool from_flow = false;
  if (p.track_flow && !cur.grey.empty() && !kf_->f.grey.empty()) {
    Eigen::Isometry3d prior = priorFrom(*kf_);
    std::vector<Match> pairs;
    auto t = Clock::now();
    tracked = trackFlow(*kf_, cur, have_velocity ? &prior : nullptr, &pairs, &cur_pyramid, p.depth_icp ? &tracks2d : nullptr);
    r.times.detect += msSince(t);
    t = Clock::now();
    if (resync) tracked_raw = tracked.points;
    if (have_velocity) syncDepth(tracked, velocity_, velocity_dt_us_);
    r.times.depth += msSince(t);
    e = estimatePairs(*kf_, tracked, pairs, covariances(tracked), have_velocity ? &prior : nullptr, rng);
    from_flow = e.ok;
  }
  // Detection and matching: every frame without flow; with flow, when tracking failed or left too
  // few inliers (the frame will become a keyframe and needs keypoints of its own anyway).
  std::vector<Eigen::Vector3d> raw_points;  // cur's points before synchronisation (when cur_synced)
  bool cur_synced = false;
  std::vector<Eigen::Matrix3d> cov_cur;
  // A tracked estimate with inliers between flow_min_inliers and kf_min_inliers stands: the frame
  // becomes the next keyframe, detected off the tracking path when keyframes are deferred.
  const int check_below = p.keyframe_delay > 0 ? std::min(p.flow_min_inliers, p.kf_min_inliers) : p.kf_min_inliers;
  if (!from_flow || e.inliers < check_below) {
    ensureDetected();
    r.n_detected = cur.n_detected;
    r.n_with_depth = cur.size();
    if (have_velocity && resync) {
      raw_points = cur.points;
      syncDepth(cur, velocity_, velocity_dt_us_);
      cur_synced = true;
    }
    cov_cur = covariances(cur);
    if (cur.size() >= p.min_inliers) {
      Eigen::Isometry3d prior = priorFrom(*kf_);
      Estimate em = estimate(*kf_, cur, cov_cur, have_velocity ? &prior : nullptr, rng);
      if (!em.ok && prev_ && prev_->f.seq != kf_->f.seq) {
        // The keyframe is out of reach: try the last frame with keypoints.
        prior = priorFrom(*prev_);
        Estimate e2 = estimate(*prev_, cur, cov_cur, have_velocity ? &prior : nullptr, rng);
        if (e2.ok) {
          e2.match_ms += em.match_ms;
          e2.msac_ms += em.msac_ms;
          em = std::move(e2);
          used = &*prev_;
        }
      }
      if (em.ok && (!from_flow || em.inliers > e.inliers)) {
        e = std::move(em);
        from_flow = false;
      } else if (!from_flow) {
        e = std::move(em);
      }
    } else if (!from_flow) {
      e = Estimate{};
      e.status = VoStatus::kInsufficientFeatures;
      e.why = std::to_string(cur.size()) + " keypoints with depth, need " + std::to_string(p.min_inliers);
    }
  } else {
    r.n_detected = tracked.n_detected;
    r.n_with_depth = tracked.size();
  }
  if (from_flow) used = &*kf_;

  auto fail = [&](VoStatus s, std::string why) {
    r.status = s;
    r.reason = std::move(why);
    // The pose is carried by the motion prior (held without one); the keyframe is kept, unless
    // failures keep coming: then this frame becomes the keyframe at the carried pose.
    r.T_world_cur = T_world_pred;
    r.T_ref_cur = kf_->T_world.inverse() * T_world_pred;
    setCovariance(&r, nullptr);
    if (++failed_streak_ > p.max_failed_streak && cur.has_detection && cur.size() >= p.min_inliers) {
      const bool synced = cur_synced;
      adoptKeyframeNow(makeReference(std::move(cur), T_world_pred, cov_cur, std::move(cur_pyramid)), &r, nullptr);
      kf_->synced = synced;
      r.T_world_cur = kf_->T_world;
      pending_.reset();
      prev_ = kf_;
      T_world_prev_ = kf_->T_world;
      prev_utime_ = r.utime;
      failed_streak_ = 0;
      velocity_dt_us_ = 0;
      r.reference_reset = true;
      r.is_keyframe = true;
    }
    return r;
  };
  r.times.match += e.match_ms;
  r.times.ransac1 += e.msac_ms;
  r.times.refine += e.refine_ms;
  r.n_matched = e.matched;
  r.n_loop1 = e.msac_inliers;
  r.n_loop2 = e.inliers;

  // A step no camera on a robot or in a hand makes (a degenerate fit on a few pairs: seen on a
  // bare wall, 6 inliers put the camera hundreds of metres away) fails the frame. It is judged
  // against the last tracked pose over the time since it: after failed or repeated frames the
  // last pose was only the prior's guess.
  auto implausible = [&](const Eigen::Isometry3d& T_world_cur, int inliers) -> std::string {
    if (!(p.max_speed_m_s > 0) || last_frame_utime <= 0) return {};
    const bool gap = prev_utime_ > 0 && prev_utime_ < last_frame_utime;
    const int64_t since = gap ? prev_utime_ : last_frame_utime;
    const Eigen::Isometry3d& from = gap ? T_world_prev_ : T_world_last_;
    const double dt_s = std::max(1.0 / 30.0, 1e-6 * static_cast<double>(cur.utime - since));
    const double step_m = (from.inverse() * T_world_cur).translation().norm();
    if (step_m <= p.max_speed_m_s * dt_s) return {};
    std::ostringstream why;
    why << "implausible motion: " << step_m << " m in " << dt_s << " s (max_speed_m_s " << p.max_speed_m_s << ") from "
        << inliers;
    return why.str();
  };

  if (!e.ok && p.depth_icp) {
    // The image gives no motion: the depth may.
    const auto t = Clock::now();
    DepthEstimate d = estimateDepth(cur, T_world_pred);
    r.times.refine += msSince(t);
    std::string bad = d.ok ? implausible(d.T_world, d.icp.pairs) : std::string();
    if (d.ok && bad.empty()) {
      r.status = VoStatus::kSuccess;
      r.motion_source = MotionSource::kDepth;
      r.weak_directions = d.icp.weak_directions;
      r.weak_axes = d.icp.weak_axes;
      r.reason = "depth ICP against frame " + std::to_string(depth_ref_->seq) + ": " + std::to_string(d.icp.pairs) + " pairs";
      if (d.icp.weak_directions > 0) r.reason += ", left to the prior: " + weakAxesString(d.icp.weak_axes);
      r.reason += " (image: " + e.why + ")";
      r.ref_seq = depth_ref_->seq;
      r.T_ref_cur = d.icp.T_ref_cur;
      r.T_world_cur = d.T_world;
      r.residual_rms_m = d.icp.rms_m;
      // Not yet calibrated for ICP (its pairs are neighbouring pixels, far from independent):
      // the prior's conservative covariance, growing with the time since the last feature frame.
      setCovariance(&r, nullptr);
      // A frame with enough keypoints of its own becomes the keyframe at its depth-only pose:
      // the frames after it are tracked from this view.
      const bool forward = r.utime > prev_utime_;
      if (cur.has_detection && cur.size() >= p.flow_min_inliers) {
        adoptKeyframeNow(makeReference(std::move(cur), d.T_world, cov_cur, std::move(cur_pyramid)), &r, nullptr);
        kf_->synced = cur_synced;
        r.T_world_cur = kf_->T_world;
        pending_.reset();
        prev_ = kf_;
        r.is_keyframe = true;
      }
      if (forward) {
        velocity_ = T_world_prev_.inverse() * r.T_world_cur;
        velocity_dt_us_ = r.utime - prev_utime_;
      }
      T_world_prev_ = r.T_world_cur;
      prev_utime_ = r.utime;
      failed_streak_ = 0;
      if (r.is_keyframe || d.icp.valid_fraction < kDepthRefMinOverlap || r.seq >= depth_ref_->seq + kDepthRefMaxAge)
        depth_ref_ = DepthRef{r.seq, cur_depth, r.T_world_cur, d.cur_pyramid};
      return r;
    }
    e.why += "; " + (d.ok ? bad : d.icp.why);
    // Where the frame has no depth (a blackout, out of range) the keyframe's points still
    // project into it: PnP on their tracks.
    Eigen::Isometry3d T_kf_cur;
    int n_pnp = 0;
    std::string why_pnp;
    if (estimatePnp(*kf_, tracks2d, priorFrom(*kf_), &T_kf_cur, &n_pnp, &why_pnp)) {
      const Eigen::Isometry3d T_world_cur = orthonormalised(kf_->T_world * T_kf_cur);
      why_pnp = implausible(T_world_cur, n_pnp);
      if (why_pnp.empty()) {
        r.status = VoStatus::kSuccess;
        r.motion_source = MotionSource::kImage;
        r.reason = "PnP against keyframe " + std::to_string(kf_->f.seq) + ": " + std::to_string(n_pnp) + " of " +
                   std::to_string(tracks2d.size()) + " tracks (" + e.why + ")";
        r.ref_seq = kf_->f.seq;
        r.T_ref_cur = T_kf_cur;
        r.T_world_cur = T_world_cur;
        r.n_loop2 = e.inliers;
        setCovariance(&r, nullptr);  // as for depth ICP: the prior's, conservative
        if (r.utime > prev_utime_) {
          velocity_ = T_world_prev_.inverse() * r.T_world_cur;
          velocity_dt_us_ = r.utime - prev_utime_;
        }
        T_world_prev_ = r.T_world_cur;
        prev_utime_ = r.utime;
        failed_streak_ = 0;
        return r;
      }
    }
    e.why += "; " + why_pnp;
  }
  if (!e.ok) return fail(e.status, e.why);

  // The points were synchronised with the predicted velocity; with the estimated one they move
  // a little: synchronise again and refine once more.
  const bool forward = r.utime > prev_utime_;
  auto syncWith = [&](const Eigen::Isometry3d& T_world_cur, FrameFeatures* f) {
    syncDepth(*f, T_world_prev_.inverse() * T_world_cur, r.utime - prev_utime_);
  };
  if (forward && resync && !used->synced && used == &*kf_) {
    // A keyframe made before any motion was known: its points move to its colour time with the
    // first estimated motion (constant velocity over the step to this frame).
    Reference& k = *kf_;
    const int64_t dt_us = r.utime - k.f.utime;
    if (dt_us > 0) {
      syncDepth(k.f, e.T_ref_cur, dt_us);
      k.cov = covariances(k.f);
      k.synced = true;
      if (prev_ && prev_->f.seq == k.f.seq) prev_ = k;
    }
  }
  if (forward && resync) {
    FrameFeatures& est = from_flow ? tracked : cur;
    if (from_flow) est.points = tracked_raw;
    else if (cur_synced) est.points = raw_points;
    syncWith(used->T_world * e.T_ref_cur, &est);
    refineAgain(*used, est, covariances(est), &e);
  }

  if (std::string bad = implausible(used->T_world * e.T_ref_cur, e.inliers); !bad.empty())
    return fail(VoStatus::kRansacFailed, bad + " inliers");

  r.status = VoStatus::kSuccess;
  r.ref_seq = used->f.seq;
  r.T_ref_cur = e.T_ref_cur;
  r.T_world_cur = used->T_world * e.T_ref_cur;
  setCovariance(&r, &e);
  r.residual_rms_m = e.residual_rms_m;
  r.n_loop2 = e.inliers;
  // Optical flow from an old keyframe follows its patches through the perspective change; a
  // keyframe age bound keeps that change small.
  const bool aged = from_flow && p.kf_max_age > 0 && !pending_ && r.seq >= kf_->f.seq + static_cast<uint64_t>(p.kf_max_age);
  int kf_bound = p.kf_min_inliers;
  if (p.kf_min_fraction > 0)
    kf_bound = std::min(kf_bound, static_cast<int>(std::ceil(p.kf_min_fraction * kf_->f.size())));
  bool new_kf = used != &*kf_ || e.inliers < kf_bound || aged;
  if (new_kf && from_flow && used == &*kf_ && pending_) new_kf = false;  // the keyframe waiting comes first
  if (new_kf && from_flow && p.keyframe_delay > 0 && (cur.has_detection || frame)) {
    // Deferred keyframe: tracking stays on the old keyframe for keyframe_delay more frames, and
    // this frame's detection can run meanwhile, off the tracking path (keyframeJob()).
    Pending pk;
    if (cur.has_detection && cur_synced) cur.points = raw_points;
    pk.f = std::move(cur);
    if (!pk.f.has_detection) pk.frame = *frame;  // shares the pixels
    pk.T_world = r.T_world_cur;
    pk.pyramid = std::move(cur_pyramid);
    if (forward) {
      pk.velocity = T_world_prev_.inverse() * r.T_world_cur;
      pk.velocity_dt_us = r.utime - prev_utime_;
    }
    pk.due_seq = r.seq + static_cast<uint64_t>(p.keyframe_delay);
    pk.params_version = params_version_;
    pk.map = mapWithKeyframe();
    pending_ = std::move(pk);
    provided_.reset();
    r.is_keyframe = true;
    new_kf = false;
  } else if (new_kf) {
    ensureDetected();
  }
  // A view with too few keypoints of its own cannot serve as a reference: keep the old one.
  const bool can_reference = !r.is_keyframe && cur.has_detection && cur.size() >= p.min_inliers;
  if (!can_reference) new_kf = false;
  if (can_reference && (new_kf || !from_flow)) {
    if (from_flow) {
      // The motion came from the tracked points; the new keyframe's own keypoints follow the
      // estimated motion.
      ensureDetected();
      if (cur_synced) cur.points = raw_points;
      if (forward) syncWith(r.T_world_cur, &cur);
      cov_cur = covariances(cur);
    } else if (forward && resync) {
      cov_cur = covariances(cur);
    }
    Reference c = makeReference(std::move(cur), r.T_world_cur, cov_cur, std::move(cur_pyramid));
    if (new_kf) {
      adoptKeyframeNow(c, &r, nullptr);
      c.T_world = kf_->T_world;
      r.T_world_cur = kf_->T_world;
      pending_.reset();  // a newer keyframe replaces the one waiting
      r.is_keyframe = true;
    }
    prev_ = std::move(c);
  }
  if (forward) {
    velocity_ = T_world_prev_.inverse() * r.T_world_cur;
    velocity_dt_us_ = r.utime - prev_utime_;
  }
  T_world_prev_ = r.T_world_cur;
  prev_utime_ = r.utime;
  failed_streak_ = 0;
  if (p.depth_icp) depth_ref_ = DepthRef{r.seq, cur_depth, r.T_world_cur, nullptr};
  return r;
}

}  // namespace rgbdvo
