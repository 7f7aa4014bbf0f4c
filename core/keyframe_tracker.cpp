// The keyframe method's per-frame tracking (trackKeyframe) and its fallbacks (depth ICP, PnP).
#include "core/odometry.hpp"
#include "core/stopwatch.hpp"

#include "core/depth_icp.hpp"
#include "core/robust_motion.hpp"

#include <chrono>
#include <cstring>
#include <sstream>

namespace rgbdvo {

namespace {
using Clock = std::chrono::steady_clock;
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

/// One frame's working state while the keyframe method tracks it.
struct Odometry::KeyframeStep {
  FrameFeatures cur;              ///< the frame: its detection, or only its images until detected
  FrameResult r;                  ///< the result being filled
  const Frame* frame = nullptr;   ///< the frame itself (may be null), for lazy detection
  cv::Mat cur_depth;              ///< its depth image (shared), for the depth reference
  bool have_velocity = false;     ///< the prediction comes from a known velocity
  Eigen::Isometry3d T_world_pred = Eigen::Isometry3d::Identity();  ///< the predicted pose
  int64_t last_frame_utime = 0;   ///< capture time of the frame processed before this one
  bool resync = false;            ///< points move with the motion (rolling shutter, depth offset)
  std::mt19937_64 rng;            ///< the frame's draws
  FrameFeatures tracked;          ///< the keyframe's points tracked into the frame by optical flow
  std::vector<std::pair<int, cv::Point2f>> tracks2d;  ///< every flow track, with depth or not
  std::vector<Eigen::Vector3d> tracked_raw;  ///< tracked's points before synchronisation
  std::vector<cv::Mat> cur_pyramid;          ///< the frame's optical-flow pyramid
  Estimate e;                     ///< the motion estimate kept
  const Reference* used = nullptr;  ///< the reference e is relative to (keyframe or previous frame)
  bool from_flow = false;         ///< e came from the tracked points
  std::vector<Eigen::Vector3d> raw_points;  ///< cur's points before synchronisation (when cur_synced)
  bool cur_synced = false;        ///< cur's points were synchronised with the predicted velocity
  std::vector<Eigen::Matrix3d> cov_cur;  ///< covariances of cur's points
  bool forward = false;           ///< the frame is later than the last tracked one
};

namespace {
Eigen::Isometry3d priorFrom(const Eigen::Isometry3d& T_world_ref, const Eigen::Isometry3d& T_world_pred) {
  return Eigen::Isometry3d(T_world_ref.inverse() * T_world_pred);
}
}  // namespace

FrameResult Odometry::trackKeyframe(FrameFeatures cur, FrameResult r, const Frame* frame) {
  KeyframeStep s;
  s.cur = std::move(cur);
  s.r = std::move(r);
  s.frame = frame;
  // A frozen driver's repeated images: pose held, tracking state untouched.
  if (skipRepeatedFrame(s)) return s.r;
  // Constant-velocity prediction of the pose.
  predictPose(s);
  // The deferred keyframe that is due is adopted before the frame is tracked against it.
  if (pending_ && s.cur.seq >= pending_->due_seq) adoptDueKeyframe(&s.r, &s.T_world_pred);
  // No keyframe yet: the frame starts one (as a deferred job, or now).
  if (deferFirstKeyframe(s) || startFirstKeyframe(s)) return s.r;
  s.r.ref_seq = kf_->f.seq;
  s.rng.seed(frameSeed(params_.seed, s.cur.seq));
  s.resync = cam_.rolling_shutter_ms > 0 || (params_.depth_sync && s.cur.depth_utime != 0);
  s.used = &*kf_;
  // The motion from optical-flow tracks of the keyframe's points.
  trackFlowStep(s);
  // The motion from detection and matching, when flow is off, failed or left few inliers.
  detectAndMatchStep(s);
  // No motion from the image: depth ICP, then PnP on the flow tracks.
  if (!s.e.ok && params_.depth_icp && (depthIcpStep(s) || pnpStep(s))) return s.r;
  // Nothing gave a motion: the prior carries the pose.
  if (!s.e.ok) {
    failFrame(s, s.e.status, s.e.why);
    return s.r;
  }
  // The points re-synchronised with the estimated velocity, and one more refinement.
  s.forward = s.r.utime > prev_utime_;
  resyncAndRefine(s);
  // Speed gate: a step no camera makes fails the frame.
  if (std::string bad = implausible(s, s.used->T_world * s.e.T_ref_cur, s.e.inliers); !bad.empty()) {
    failFrame(s, VoStatus::kRansacFailed, bad + " inliers");
    return s.r;
  }
  acceptEstimate(s);
  // Keyframe decision; with keyframe_delay the new keyframe is deferred, else it needs keypoints now.
  bool new_kf = wantsKeyframe(s);
  if (new_kf && s.from_flow && params_.keyframe_delay > 0 && (s.cur.has_detection || s.frame)) {
    deferKeyframe(s);
    new_kf = false;
  } else if (new_kf) {
    ensureDetected(s);
  }
  // The frame becomes the fallback reference (and the keyframe when chosen).
  updateReferences(s, new_kf);
  // Velocity, last tracked pose and the depth reference move to this frame.
  advanceTrackedState(s.r, s.forward);
  if (params_.depth_icp) depth_ref_ = DepthRef{s.r.seq, s.cur_depth, s.r.T_world_cur, nullptr};
  return s.r;
}

void Odometry::ensureDetected(KeyframeStep& s) {
  // `cur` may hold only the frame's images (optical-flow frames from process()); detection then
  // runs here, only when the frame needs keypoints of its own.
  if (s.cur.has_detection || !s.frame) return;
  FrameFeatures d = detect(*s.frame);
  s.r.times.detect += d.detect_ms;
  s.r.times.depth += d.depth_ms;
  s.cur = std::move(d);
}

Odometry::Reference Odometry::makeReference(FrameFeatures f, const Eigen::Isometry3d& T_world,
                                            std::vector<Eigen::Matrix3d> cov, std::vector<cv::Mat> pyramid) const {
  Reference k;
  k.f = std::move(f);
  k.T_world = T_world;
  k.cov = std::move(cov);
  k.pyramid = std::move(pyramid);
  if (k.cov.empty()) k.cov = covariances(k.f);
  return k;
}

bool Odometry::skipRepeatedFrame(KeyframeStep& s) {
  // A frozen driver repeats its last images: no new measurement. The pose is held and the
  // tracking state (last tracked frame, its time, the velocity) left as it was, so that the
  // motion after the freeze is judged over the time it really took.
  FrameResult& r = s.r;
  if (repeatsLastFrame(s.cur)) {
    r.status = VoStatus::kRepeatedFrame;
    r.reason = "images identical to frame " + std::to_string(last_seq_) + "'s (a frozen camera driver?): pose held";
    r.T_world_cur = T_world_last_;
    r.ref_seq = kf_ ? kf_->f.seq : last_seq_;
    if (kf_) r.T_ref_cur = kf_->T_world.inverse() * T_world_last_;
    return true;
  }
  last_grey_ = s.cur.grey;
  last_depth_ = s.cur.depth;
  last_seq_ = s.cur.seq;
  s.cur_depth = s.cur.depth;
  return false;
}

void Odometry::predictPose(KeyframeStep& s) {
  // Constant-velocity prediction of this frame's pose from the last pose, extrapolated through
  // failed frames for at most max_extrapolation_s after the last tracked one, then held.
  const VoParams& p = params_;
  s.have_velocity = p.motion_prior && velocity_dt_us_ > 0 && last_utime_ > 0;
  s.T_world_pred = T_world_last_;
  if (s.have_velocity) {
    double f = static_cast<double>(s.cur.utime - last_utime_) / static_cast<double>(velocity_dt_us_);
    if (!(f > 0)) f = 1.0;  // timestamps not increasing: assume one frame interval
    f = std::min(f, 4.0);
    if (p.max_extrapolation_s > 0 && prev_utime_ > 0 && last_utime_ > prev_utime_) {
      const double done = static_cast<double>(last_utime_ - prev_utime_) / static_cast<double>(velocity_dt_us_);
      const double allowed = 1e6 * p.max_extrapolation_s / static_cast<double>(velocity_dt_us_);
      f = std::clamp(allowed - done, 0.0, f);
    }
    s.T_world_pred = T_world_last_ * scaleMotion(velocity_, f);
  }
  s.last_frame_utime = last_utime_;
  last_utime_ = s.cur.utime;
}

bool Odometry::deferFirstKeyframe(KeyframeStep& s) {
  const VoParams& p = params_;
  if (kf_ || pending_ || s.cur.has_detection || !s.frame || !p.track_flow || p.keyframe_delay <= 0 || matcher_) return false;
  // The first frame's pose is the initial pose whatever its keypoints, so it is published now;
  // its detection, which makes it the first keyframe, becomes a job due at the next frame
  // (keyframeJob()). A view without enough keypoints is found out then, and the next frame
  // is tried the same way.
  FrameResult& r = s.r;
  Pending pk;
  pk.f = std::move(s.cur);
  pk.frame = *s.frame;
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
    return true;
  }
  r.status = VoStatus::kFirstFrame;
  r.ref_seq = r.seq;
  return true;
}

bool Odometry::startFirstKeyframe(KeyframeStep& s) {
  if (kf_) return false;
  const VoParams& p = params_;
  FrameResult& r = s.r;
  ensureDetected(s);
  r.n_detected = s.cur.n_detected;
  r.n_with_depth = s.cur.size();
  r.T_world_cur = T_world_ref_;  // the initial pose
  if (s.cur.size() < p.min_inliers) {
    r.status = VoStatus::kInsufficientFeatures;
    r.reason = std::to_string(s.cur.size()) + " keypoints with depth, need " + std::to_string(p.min_inliers) + " for a keyframe";
    return true;
  }
  r.status = VoStatus::kFirstFrame;
  r.ref_seq = s.cur.seq;
  r.is_keyframe = true;
  kf_ = makeReference(std::move(s.cur), T_world_ref_, {}, {});
  startAtFirstKeyframe();
  return true;
}

void Odometry::trackFlowStep(KeyframeStep& s) {
  const VoParams& p = params_;
  if (!p.track_flow || s.cur.grey.empty() || kf_->f.grey.empty()) return;
  Eigen::Isometry3d prior = priorFrom(kf_->T_world, s.T_world_pred);
  std::vector<Match> pairs;
  auto t = Clock::now();
  s.tracked = trackFlow(*kf_, s.cur, s.have_velocity ? &prior : nullptr, &pairs, &s.cur_pyramid,
                        p.depth_icp ? &s.tracks2d : nullptr);
  s.r.times.detect += msSince(t);
  t = Clock::now();
  if (s.resync) s.tracked_raw = s.tracked.points;
  if (s.have_velocity) syncDepth(s.tracked, velocity_, velocity_dt_us_);
  s.r.times.depth += msSince(t);
  s.e = estimatePairs(*kf_, s.tracked, pairs, covariances(s.tracked), s.have_velocity ? &prior : nullptr, s.rng);
  s.from_flow = s.e.ok;
}

void Odometry::detectAndMatchStep(KeyframeStep& s) {
  // Detection and matching: every frame without flow; with flow, when tracking failed or left too
  // few inliers (the frame will become a keyframe and needs keypoints of its own anyway).
  const VoParams& p = params_;
  FrameResult& r = s.r;
  // A tracked estimate with inliers between flow_min_inliers and kf_min_inliers stands: the frame
  // becomes the next keyframe, detected off the tracking path when keyframes are deferred.
  const int check_below = p.keyframe_delay > 0 ? std::min(p.flow_min_inliers, p.kf_min_inliers) : p.kf_min_inliers;
  if (!s.from_flow || s.e.inliers < check_below) {
    ensureDetected(s);
    r.n_detected = s.cur.n_detected;
    r.n_with_depth = s.cur.size();
    if (s.have_velocity && s.resync) {
      s.raw_points = s.cur.points;
      syncDepth(s.cur, velocity_, velocity_dt_us_);
      s.cur_synced = true;
    }
    s.cov_cur = covariances(s.cur);
    if (s.cur.size() >= p.min_inliers) {
      matchStep(s);
    } else if (!s.from_flow) {
      s.e = Estimate{};
      s.e.status = VoStatus::kInsufficientFeatures;
      s.e.why = std::to_string(s.cur.size()) + " keypoints with depth, need " + std::to_string(p.min_inliers);
    }
  } else {
    r.n_detected = s.tracked.n_detected;
    r.n_with_depth = s.tracked.size();
  }
  if (s.from_flow) s.used = &*kf_;
  r.times.match += s.e.match_ms;
  r.times.ransac1 += s.e.msac_ms;
  r.times.refine += s.e.refine_ms;
  r.n_matched = s.e.matched;
  r.n_loop1 = s.e.msac_inliers;
  r.n_loop2 = s.e.inliers;
}

void Odometry::matchStep(KeyframeStep& s) {
  Eigen::Isometry3d prior = priorFrom(kf_->T_world, s.T_world_pred);
  Estimate em = estimate(*kf_, s.cur, s.cov_cur, s.have_velocity ? &prior : nullptr, s.rng);
  if (!em.ok && prev_ && prev_->f.seq != kf_->f.seq) {
    // The keyframe is out of reach: try the last frame with keypoints.
    prior = priorFrom(prev_->T_world, s.T_world_pred);
    Estimate e2 = estimate(*prev_, s.cur, s.cov_cur, s.have_velocity ? &prior : nullptr, s.rng);
    if (e2.ok) {
      e2.match_ms += em.match_ms;
      e2.msac_ms += em.msac_ms;
      em = std::move(e2);
      s.used = &*prev_;
    }
  }
  if (em.ok && (!s.from_flow || em.inliers > s.e.inliers)) {
    s.e = std::move(em);
    s.from_flow = false;
  } else if (!s.from_flow) {
    s.e = std::move(em);
  }
}

void Odometry::failFrame(KeyframeStep& s, VoStatus status, std::string why) {
  const VoParams& p = params_;
  FrameResult& r = s.r;
  r.status = status;
  r.reason = std::move(why);
  // The pose is carried by the motion prior (held without one); the keyframe is kept, unless
  // failures keep coming: then this frame becomes the keyframe at the carried pose.
  r.T_world_cur = s.T_world_pred;
  r.T_ref_cur = kf_->T_world.inverse() * s.T_world_pred;
  setCovariance(&r, nullptr);
  if (++failed_streak_ > p.max_failed_streak && s.cur.has_detection && s.cur.size() >= p.min_inliers) {
    const bool synced = s.cur_synced;
    adoptKeyframeNow(makeReference(std::move(s.cur), s.T_world_pred, s.cov_cur, std::move(s.cur_pyramid)), &r, nullptr);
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
}

std::string Odometry::implausible(const KeyframeStep& s, const Eigen::Isometry3d& T_world_cur, int inliers) const {
  // A step no camera on a robot or in a hand makes (a degenerate fit on a few pairs: seen on a
  // bare wall, 6 inliers put the camera hundreds of metres away) fails the frame. It is judged
  // against the last tracked pose over the time since it: after failed or repeated frames the
  // last pose was only the prior's guess.
  const VoParams& p = params_;
  if (!(p.max_speed_m_s > 0) || s.last_frame_utime <= 0) return {};
  const bool gap = prev_utime_ > 0 && prev_utime_ < s.last_frame_utime;
  const int64_t since = gap ? prev_utime_ : s.last_frame_utime;
  const Eigen::Isometry3d& from = gap ? T_world_prev_ : T_world_last_;
  const double dt_s = std::max(1.0 / 30.0, 1e-6 * static_cast<double>(s.cur.utime - since));
  const double step_m = (from.inverse() * T_world_cur).translation().norm();
  if (step_m <= p.max_speed_m_s * dt_s) return {};
  std::ostringstream why;
  why << "implausible motion: " << step_m << " m in " << dt_s << " s (max_speed_m_s " << p.max_speed_m_s << ") from "
      << inliers;
  return why.str();
}

bool Odometry::depthIcpStep(KeyframeStep& s) {
  // The image gives no motion: the depth may.
  const VoParams& p = params_;
  FrameResult& r = s.r;
  const auto t = Clock::now();
  DepthEstimate d = estimateDepth(s.cur, s.T_world_pred);
  r.times.refine += msSince(t);
  std::string bad = d.ok ? implausible(s, d.T_world, d.icp.pairs) : std::string();
  if (!d.ok || !bad.empty()) {
    s.e.why += "; " + (d.ok ? bad : d.icp.why);
    return false;
  }
  r.status = VoStatus::kSuccess;
  r.motion_source = MotionSource::kDepth;
  r.weak_directions = d.icp.weak_directions;
  r.weak_axes = d.icp.weak_axes;
  r.reason = "depth ICP against frame " + std::to_string(depth_ref_->seq) + ": " + std::to_string(d.icp.pairs) + " pairs";
  if (d.icp.weak_directions > 0) r.reason += ", left to the prior: " + weakAxesString(d.icp.weak_axes);
  r.reason += " (image: " + s.e.why + ")";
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
  if (s.cur.has_detection && s.cur.size() >= p.flow_min_inliers) {
    adoptKeyframeNow(makeReference(std::move(s.cur), d.T_world, s.cov_cur, std::move(s.cur_pyramid)), &r, nullptr);
    kf_->synced = s.cur_synced;
    r.T_world_cur = kf_->T_world;
    pending_.reset();
    prev_ = kf_;
    r.is_keyframe = true;
  }
  advanceTrackedState(r, forward);
  if (r.is_keyframe || d.icp.valid_fraction < kDepthRefMinOverlap || r.seq >= depth_ref_->seq + kDepthRefMaxAge)
    depth_ref_ = DepthRef{r.seq, s.cur_depth, r.T_world_cur, d.cur_pyramid};
  return true;
}

bool Odometry::pnpStep(KeyframeStep& s) {
  // Where the frame has no depth (a blackout, out of range) the keyframe's points still
  // project into it: PnP on their tracks.
  FrameResult& r = s.r;
  Eigen::Isometry3d T_kf_cur;
  int n_pnp = 0;
  std::string why_pnp;
  if (estimatePnp(*kf_, s.tracks2d, priorFrom(kf_->T_world, s.T_world_pred), &T_kf_cur, &n_pnp, &why_pnp)) {
    const Eigen::Isometry3d T_world_cur = orthonormalised(kf_->T_world * T_kf_cur);
    why_pnp = implausible(s, T_world_cur, n_pnp);
    if (why_pnp.empty()) {
      r.status = VoStatus::kSuccess;
      r.motion_source = MotionSource::kImage;
      r.reason = "PnP against keyframe " + std::to_string(kf_->f.seq) + ": " + std::to_string(n_pnp) + " of " +
                 std::to_string(s.tracks2d.size()) + " tracks (" + s.e.why + ")";
      r.ref_seq = kf_->f.seq;
      r.T_ref_cur = T_kf_cur;
      r.T_world_cur = T_world_cur;
      r.n_loop2 = s.e.inliers;
      setCovariance(&r, nullptr);  // as for depth ICP: the prior's, conservative
      advanceTrackedState(r, r.utime > prev_utime_);
      return true;
    }
  }
  s.e.why += "; " + why_pnp;
  return false;
}

void Odometry::syncWith(const KeyframeStep& s, const Eigen::Isometry3d& T_world_cur, FrameFeatures* f) const {
  syncDepth(*f, T_world_prev_.inverse() * T_world_cur, s.r.utime - prev_utime_);
}

void Odometry::resyncAndRefine(KeyframeStep& s) {
  // The points were synchronised with the predicted velocity; with the estimated one they move
  // a little: synchronise again and refine once more.
  if (s.forward && s.resync && !s.used->synced && s.used == &*kf_) {
    // A keyframe made before any motion was known: its points move to its colour time with the
    // first estimated motion (constant velocity over the step to this frame).
    Reference& k = *kf_;
    const int64_t dt_us = s.r.utime - k.f.utime;
    if (dt_us > 0) {
      syncDepth(k.f, s.e.T_ref_cur, dt_us);
      k.cov = covariances(k.f);
      k.synced = true;
      if (prev_ && prev_->f.seq == k.f.seq) prev_ = k;
    }
  }
  if (s.forward && s.resync) {
    FrameFeatures& est = s.from_flow ? s.tracked : s.cur;
    if (s.from_flow) est.points = s.tracked_raw;
    else if (s.cur_synced) est.points = s.raw_points;
    syncWith(s, s.used->T_world * s.e.T_ref_cur, &est);
    refineAgain(*s.used, est, covariances(est), &s.e);
  }
}

void Odometry::acceptEstimate(KeyframeStep& s) {
  FrameResult& r = s.r;
  r.status = VoStatus::kSuccess;
  r.ref_seq = s.used->f.seq;
  r.T_ref_cur = s.e.T_ref_cur;
  r.T_world_cur = s.used->T_world * s.e.T_ref_cur;
  setCovariance(&r, &s.e);
  r.residual_rms_m = s.e.residual_rms_m;
  r.n_loop2 = s.e.inliers;
}

bool Odometry::wantsKeyframe(const KeyframeStep& s) const {
  const VoParams& p = params_;
  // Optical flow from an old keyframe follows its patches through the perspective change; a
  // keyframe age bound keeps that change small.
  const bool aged =
      s.from_flow && p.kf_max_age > 0 && !pending_ && s.r.seq >= kf_->f.seq + static_cast<uint64_t>(p.kf_max_age);
  int kf_bound = p.kf_min_inliers;
  if (p.kf_min_fraction > 0)
    kf_bound = std::min(kf_bound, static_cast<int>(std::ceil(p.kf_min_fraction * kf_->f.size())));
  bool new_kf = s.used != &*kf_ || s.e.inliers < kf_bound || aged;
  if (new_kf && s.from_flow && s.used == &*kf_ && pending_) new_kf = false;  // the keyframe waiting comes first
  return new_kf;
}

void Odometry::deferKeyframe(KeyframeStep& s) {
  // Deferred keyframe: tracking stays on the old keyframe for keyframe_delay more frames, and
  // this frame's detection can run meanwhile, off the tracking path (keyframeJob()).
  FrameResult& r = s.r;
  Pending pk;
  if (s.cur.has_detection && s.cur_synced) s.cur.points = s.raw_points;
  pk.f = std::move(s.cur);
  if (!pk.f.has_detection) pk.frame = *s.frame;  // shares the pixels
  pk.T_world = r.T_world_cur;
  pk.pyramid = std::move(s.cur_pyramid);
  if (s.forward) {
    pk.velocity = T_world_prev_.inverse() * r.T_world_cur;
    pk.velocity_dt_us = r.utime - prev_utime_;
  }
  pk.due_seq = r.seq + static_cast<uint64_t>(params_.keyframe_delay);
  pk.params_version = params_version_;
  pk.map = mapWithKeyframe();
  pending_ = std::move(pk);
  provided_.reset();
  r.is_keyframe = true;
}

void Odometry::updateReferences(KeyframeStep& s, bool new_kf) {
  FrameResult& r = s.r;
  // A view with too few keypoints of its own cannot serve as a reference: keep the old one.
  const bool can_reference = !r.is_keyframe && s.cur.has_detection && s.cur.size() >= params_.min_inliers;
  if (!can_reference || (!new_kf && s.from_flow)) return;
  if (s.from_flow) {
    // The motion came from the tracked points; the new keyframe's own keypoints follow the
    // estimated motion.
    ensureDetected(s);
    if (s.cur_synced) s.cur.points = s.raw_points;
    if (s.forward) syncWith(s, r.T_world_cur, &s.cur);
    s.cov_cur = covariances(s.cur);
  } else if (s.forward && s.resync) {
    s.cov_cur = covariances(s.cur);
  }
  Reference c = makeReference(std::move(s.cur), r.T_world_cur, s.cov_cur, std::move(s.cur_pyramid));
  if (new_kf) {
    adoptKeyframeNow(c, &r, nullptr);
    c.T_world = kf_->T_world;
    r.T_world_cur = kf_->T_world;
    pending_.reset();  // a newer keyframe replaces the one waiting
    r.is_keyframe = true;
  }
  prev_ = std::move(c);
}

void Odometry::advanceTrackedState(const FrameResult& r, bool forward) {
  if (forward) {
    velocity_ = T_world_prev_.inverse() * r.T_world_cur;
    velocity_dt_us_ = r.utime - prev_utime_;
  }
  T_world_prev_ = r.T_world_cur;
  prev_utime_ = r.utime;
  failed_streak_ = 0;
}

}  // namespace rgbdvo
