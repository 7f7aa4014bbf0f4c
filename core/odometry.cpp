#include "core/odometry.hpp"

#include "core/depth_icp.hpp"
#include "core/kabsch.hpp"
#include "core/robust_motion.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <chrono>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

namespace {
using Clock = std::chrono::steady_clock;
// A pose carried by the motion prior: the velocity may have changed by up to this much since the
// last tracked frame (1 sigma; a hand-held camera's), m/s and rad/s.
constexpr double kCarriedSpeed = 0.5;
constexpr double kCarriedRate = 1.0;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
}  // namespace

const char* toString(VoStatus s) {
  switch (s) {
    case VoStatus::kSuccess: return "SUCCESS";
    case VoStatus::kFirstFrame: return "FIRST_FRAME";
    case VoStatus::kInsufficientFeatures: return "INSUFFICIENT_FEATURES";
    case VoStatus::kInsufficientMatches: return "INSUFFICIENT_MATCHES";
    case VoStatus::kRansacFailed: return "RANSAC_FAILED";
    case VoStatus::kBadFrame: return "BAD_FRAME";
    case VoStatus::kRepeatedFrame: return "REPEATED_FRAME";
  }
  return "UNKNOWN";
}

const char* toString(MotionSource s) {
  switch (s) {
    case MotionSource::kFeatures: return "features";
    case MotionSource::kDepth: return "depth";
    case MotionSource::kImage: return "image";
  }
  return "unknown";
}

Eigen::Isometry3d orthonormalised(const Eigen::Isometry3d& T) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  out.translation() = T.translation();
  return out;
}

uint64_t frameSeed(uint64_t seed, uint64_t seq) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + seq + 0x632BE59BD9B4E019ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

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
// PnP fallback (frames without depth): RANSAC iterations, reprojection bound, pixels, and the
// tracks that must agree (at least this many, and this fraction of them).
constexpr int kPnpIterations = 100;
constexpr float kPnpReprojectionPx = 2.0f;
constexpr int kPnpMinInliers = 15;
constexpr double kPnpMinInlierRatio = 0.5;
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

Odometry::Odometry(const CameraIntrinsics& cam, const VoParams& params) : cam_(cam), params_(params) {
  if (std::string e = cam.validate(); !e.empty()) throw std::invalid_argument(e);
  if (std::string e = validate(params); !e.empty()) throw std::invalid_argument(e);
}

void Odometry::setParams(const VoParams& p) {
  if (std::string e = validate(p); !e.empty()) throw std::invalid_argument(e);
  params_ = p;
  ++params_version_;
}

const FrameFeatures* Odometry::reference() const {
  if (params_.vo_method() == VoMethod::kKeyframe) return kf_ ? &kf_->f : nullptr;
  return ref_ ? &*ref_ : nullptr;
}

void Odometry::reset() {
  ref_.reset();
  T_world_ref_.setIdentity();
  T_world_last_.setIdentity();
  failed_streak_ = 0;
  kf_.reset();
  prev_.reset();
  velocity_.setIdentity();
  velocity_dt_us_ = 0;
  T_world_prev_.setIdentity();
  prev_utime_ = 0;
  pending_.reset();
  provided_.reset();
  last_utime_ = 0;
  map_.clear();
  last_grey_.release();
  last_depth_.release();
  last_seq_ = 0;
  depth_ref_.reset();
  no_first_keyframe_why_.clear();
  cov_last_ok_ = false;
}

FrameResult Odometry::process(const Frame& f) {
  const auto t0 = Clock::now();
  FrameResult r;
  r.seq = f.seq;
  r.utime = f.utime;
  r.params_version = params_version_;
  if (std::string e = validateFrame(f, cam_.width, cam_.height); !e.empty()) {
    r.status = VoStatus::kBadFrame;
    r.reason = e;
    last_detection_.reset();
    // The paper's method holds the reference's pose; the keyframe method holds the last pose.
    if (params_.vo_method() == VoMethod::kPaper) T_world_last_ = T_world_ref_;
    r.T_world_cur = T_world_last_;
    r.times.total = msSince(t0);
    return r;
  }
  if (params_.vo_method() == VoMethod::kKeyframe && params_.track_flow && (kf_ || params_.keyframe_delay > 0)) {
    // Optical-flow frame (or the first, whose detection can be deferred): only the images;
    // trackKeyframe detects if the frame needs keypoints.
    last_detection_.reset();
    FrameFeatures cur;
    cur.seq = f.seq;
    cur.utime = f.utime;
    cur.depth_utime = f.depth_utime;
    cur.depth = f.depth;
    cur.has_detection = false;
    const auto tg = Clock::now();
    cv::cvtColor(f.rgb, cur.grey, cv::COLOR_BGR2GRAY);
    normaliseContrast(&cur.grey, params_.grey_min_contrast);
    r.times.detect = msSince(tg);
    r = processImpl(std::move(cur), r.times.detect, &f);
    r.times.total = msSince(t0);
    return r;
  }
  r = processImpl(detect(f), 0.0, &f);
  r.times.total = msSince(t0);
  return r;
}

VoParams Odometry::keyframeDetectionParams() const {
  VoParams det = params_;
  det.detect_floor_tau = 0;
  return det;
}

VoParams Odometry::detectionParams() const {
  VoParams det = params_;
  if (params_.detect_floor_tau > 0 && params_.detect_floor_tau < params_.tau_a) det.tau_a = params_.detect_floor_tau;
  return det;
}

std::shared_ptr<const FrameFeatures> Odometry::detectFloor(const Frame& f) const {
  ++detections_;
  return std::make_shared<const FrameFeatures>(detector_ ? detector_(f, detectionParams()) : extractFeatures(f, cam_, detectionParams()));
}

FrameFeatures Odometry::selectForParams(const FrameFeatures& all) const {
  const bool floor = params_.detect_floor_tau > 0 && params_.detect_floor_tau < params_.tau_a;
  FrameFeatures feats = floor ? selectByResponse(all, params_.tau_a) : all;
  feats.detect_ms = all.detect_ms;
  feats.depth_ms = all.depth_ms;
  return feats;
}

FrameFeatures Odometry::detect(const Frame& f) {
  auto all = detectFloor(f);
  last_detection_ = all;
  return selectForParams(*all);
}

uint64_t Odometry::pendingKeyframeDue() const { return pending_ ? pending_->due_seq : 0; }

FrameResult Odometry::processFeatures(FrameFeatures cur) { return processImpl(std::move(cur), 0.0, nullptr); }

FrameResult Odometry::processImpl(FrameFeatures cur, double grey_ms, const Frame* frame) {
  const auto t0 = Clock::now();
  FrameResult r;
  r.seq = cur.seq;
  r.utime = cur.utime;
  r.params_version = params_version_;
  r.times.detect = cur.has_detection ? cur.detect_ms : grey_ms;
  r.times.depth = cur.has_detection ? cur.depth_ms : 0.0;
  const double before = r.times.detect + r.times.depth;
  r = params_.vo_method() == VoMethod::kPaper ? track(std::move(cur), r) : trackKeyframe(std::move(cur), r, frame);
  T_world_last_ = r.T_world_cur;
  // Stage times measured inside (lazy detection, flow) are already in r.times.detect / depth.
  r.times.total = before + msSince(t0);
  return r;
}

FrameResult Odometry::track(FrameFeatures cur, FrameResult r) {
  const VoParams& p = params_;
  r.n_detected = cur.n_detected;
  r.n_with_depth = cur.size();
  r.T_ref_cur.setIdentity();
  r.T_world_cur = T_world_ref_;

  if (!ref_) {
    if (cur.size() < p.min_inliers) {
      r.status = VoStatus::kInsufficientFeatures;
      r.reason = std::to_string(cur.size()) + " keypoints with depth, need " + std::to_string(p.min_inliers) + " for a reference";
      return r;
    }
    r.status = VoStatus::kFirstFrame;
    r.ref_seq = cur.seq;
    r.is_keyframe = true;
    ref_ = std::move(cur);
    return r;
  }
  r.ref_seq = ref_->seq;

  auto fail = [&](VoStatus s, std::string why) {
    r.status = s;
    r.reason = std::move(why);
    // Pose held at the reference; the reference is kept so the next frame can bridge this one,
    // unless failures keep coming (then the newest frame with features becomes the reference).
    if (++failed_streak_ > p.max_failed_streak && cur.size() >= p.min_inliers) {
      ref_ = std::move(cur);
      failed_streak_ = 0;
      r.reference_reset = true;
      r.is_keyframe = true;
    }
    return r;
  };

  if (cur.size() < p.min_inliers)
    return fail(VoStatus::kInsufficientFeatures, std::to_string(cur.size()) + " keypoints with depth, need " + std::to_string(p.min_inliers));

  auto t = Clock::now();
  const std::vector<Match> matches = matcher_ ? matcher_(*ref_, cur, p.max_hamming) : crossCheckMatch(*ref_, cur, p.max_hamming);
  r.times.match = msSince(t);
  r.n_matched = static_cast<int>(matches.size());
  if (r.n_matched < p.min_inliers)
    return fail(VoStatus::kInsufficientMatches, std::to_string(r.n_matched) + " matches, need " + std::to_string(p.min_inliers));

  // src: current-frame points, dst: reference points, so the fit is T_ref_cur.
  std::vector<Eigen::Vector3d> src, dst;
  src.reserve(matches.size());
  dst.reserve(matches.size());
  std::vector<int> all(matches.size());
  for (size_t k = 0; k < matches.size(); ++k) {
    src.push_back(cur.points[matches[k].cur]);
    dst.push_back(ref_->points[matches[k].prev]);
    all[k] = static_cast<int>(k);
  }
  std::mt19937_64 rng(frameSeed(p.seed, cur.seq));

  t = Clock::now();
  RansacOptions o1{p.d_e1_m, p.gamma_o1, p.ransac_draws, p.ransac_growth, p.ransac_max_raises};
  const RansacResult l1 = ransacKabsch(src, dst, all, o1, rng);
  r.times.ransac1 = msSince(t);
  r.d_e1_used_m = l1.threshold_m;
  r.raises1 = l1.raises;
  r.n_loop1 = static_cast<int>(l1.inliers.size());
  if (!l1.ok || r.n_loop1 < p.min_inliers)
    return fail(VoStatus::kRansacFailed, "loop 1: no candidate reached gamma_o1 up to d_E1 = " + std::to_string(l1.threshold_m) + " m");

  t = Clock::now();
  RansacOptions o2{p.d_e2_m, p.gamma_o2, p.ransac_draws, p.ransac_growth, p.ransac_max_raises};
  const RansacResult l2 = ransacKabsch(src, dst, l1.inliers, o2, rng);
  r.times.ransac2 = msSince(t);
  r.d_e2_used_m = l2.threshold_m;
  r.raises2 = l2.raises;
  r.n_loop2 = static_cast<int>(l2.inliers.size());
  if (!l2.ok || r.n_loop2 < p.min_inliers)
    return fail(VoStatus::kRansacFailed, "loop 2: no candidate reached gamma_o2 up to d_E2 = " + std::to_string(l2.threshold_m) + " m");

  t = Clock::now();
  Eigen::Isometry3d T_ref_cur;
  if (!kabsch(src, dst, l2.inliers, &T_ref_cur))
    return fail(VoStatus::kRansacFailed, "final Kabsch degenerate (collinear survivors)");
  r.residual_rms_m = residualRms(src, dst, l2.inliers, T_ref_cur);
  r.times.refine = msSince(t);

  r.status = VoStatus::kSuccess;
  r.T_ref_cur = T_ref_cur;
  r.T_world_cur = T_world_ref_ * T_ref_cur;
  T_world_ref_ = r.T_world_cur;
  ref_ = std::move(cur);
  r.is_keyframe = true;
  failed_streak_ = 0;
  return r;
}

// ------------------------------------------------------------------------------ keyframe method

std::vector<Eigen::Matrix3d> Odometry::covariances(const FrameFeatures& f) const {
  std::vector<Eigen::Matrix3d> cov(f.points.size());
  const double focal = 0.5 * (std::abs(cam_.fx) + std::abs(cam_.fy));
  for (size_t i = 0; i < cov.size(); ++i) {
    // Localisation error grows with the keypoint's scale; AKAZE's finest keypoints have size ~4.8 px.
    const double scale = std::max(1.0, static_cast<double>(f.keypoints[i].size) / 4.8);
    cov[i] = pointCovariance(f.points[i], params_.pixel_noise_px * std::sqrt(scale), focal, params_.depth_noise_k);
  }
  return cov;
}

void Odometry::syncDepth(FrameFeatures& f, const Eigen::Isometry3d& velocity, int64_t dt_us) const {
  const double readout_us = cam_.rolling_shutter_ms * 1e3;
  const bool offset = params_.depth_sync && f.depth_utime != 0 && f.depth_utime != f.utime;
  if ((!offset && readout_us <= 0) || dt_us <= 0) return;
  // velocity maps a frame's points into the frame before it, so scaleMotion(velocity, s) maps
  // coordinates of the camera s frame intervals later into the earlier camera's.
  const double dt = static_cast<double>(dt_us);
  const double depth_lag = offset ? static_cast<double>(f.utime - f.depth_utime) : 0.0;
  if (!(std::abs(depth_lag) <= 2.0 * dt)) return;  // beyond two intervals: not a stream offset
  const bool have_depth = offset && !f.depth.empty() && f.depth.type() == CV_16UC1;
  const double inv_scale = 1.0 / cam_.depth_scale;
  const double rows = std::max(1, cam_.height);
  for (size_t i = 0; i < f.points.size(); ++i) {
    Eigen::Vector3d& p = f.points[i];
    if (p.z() <= 0.05) continue;
    // A rolling shutter exposes row v at utime + readout (v / rows - 1/2).
    const double row_lag = readout_us * (f.keypoints[i].pt.y / rows - 0.5);
    Eigen::Vector3d p_row = p;
    if (offset) {
      // Where the keypoint's surface was when the depth image was taken: the colour pixel moved by
      // the camera's motion over the offset (a shift; lens distortion barely changes it).
      const Eigen::Isometry3d T_depth_row = scaleMotion(velocity, (depth_lag + row_lag) / dt);
      const Eigen::Vector3d q = T_depth_row * p;
      if (q.z() <= 0.05) continue;
      Eigen::Vector3d q_meas = q;
      if (have_depth) {
        const Eigen::Vector2d shift = cam_.project(q) - cam_.project(p);
        const int u = cvRound(f.keypoints[i].pt.x + shift.x()), v = cvRound(f.keypoints[i].pt.y + shift.y());
        if (u >= 0 && v >= 0 && u < f.depth.cols && v < f.depth.rows) {
          const uint16_t d = f.depth.at<uint16_t>(v, u);
          const double z = d * inv_scale;
          // A missing or distant reading (another surface) keeps the transported point.
          if (d != 0 && std::abs(z - q.z()) <= params_.max_depth_step_m) q_meas = q * (z / q.z());
        }
      }
      p_row = T_depth_row.inverse() * q_meas;
    }
    p = readout_us > 0 ? Eigen::Vector3d(scaleMotion(velocity, row_lag / dt) * p_row) : p_row;
  }
}

Odometry::Estimate Odometry::estimate(const Reference& ref, const FrameFeatures& cur, const std::vector<Eigen::Matrix3d>& cov_cur,
                                      const Eigen::Isometry3d* prior, std::mt19937_64& rng) const {
  const VoParams& p = params_;
  auto t = Clock::now();
  const std::vector<Match> matches = matcher_ ? matcher_(ref.f, cur, p.max_hamming) : crossCheckMatch(ref.f, cur, p.max_hamming);
  const double match_ms = msSince(t);
  Estimate e = estimatePairs(ref, cur, matches, cov_cur, prior, rng);
  e.match_ms += match_ms;
  return e;
}

Odometry::Estimate Odometry::estimatePairs(const Reference& ref, const FrameFeatures& cur, const std::vector<Match>& matches,
                                           const std::vector<Eigen::Matrix3d>& cov_cur, const Eigen::Isometry3d* prior,
                                           std::mt19937_64& rng) const {
  const VoParams& p = params_;
  Estimate e;
  e.matched = static_cast<int>(matches.size());
  if (e.matched < p.min_inliers) {
    e.status = VoStatus::kInsufficientMatches;
    e.why = std::to_string(e.matched) + " matches with keyframe " + std::to_string(ref.f.seq) + ", need " + std::to_string(p.min_inliers);
    return e;
  }
  // src: current-frame points, dst: reference points, so the fit is T_ref_cur.
  const size_t n = matches.size();
  std::vector<Eigen::Vector3d> src(n), dst(n);
  std::vector<Eigen::Matrix3d> cs(n), cd(n);
  std::vector<double> var(n);
  for (size_t k = 0; k < n; ++k) {
    src[k] = cur.points[matches[k].cur];
    dst[k] = ref.f.points[matches[k].prev];
    cs[k] = cov_cur[matches[k].cur];
    cd[k] = ref.cov[matches[k].prev];
    var[k] = cs[k].trace() + cd[k].trace();
  }
  auto t = Clock::now();
  MsacOptions mo;
  mo.threshold_sigma = p.msac_threshold;
  mo.max_iterations = p.msac_iterations;
  const MsacResult m = msacKabsch(src, dst, var, mo, rng, prior);
  e.msac_ms = msSince(t);
  e.msac_inliers = static_cast<int>(m.inliers.size());
  if (!m.ok || e.msac_inliers < p.min_inliers) {
    e.status = VoStatus::kRansacFailed;
    e.why = "MSAC: " + std::to_string(e.msac_inliers) + " inliers of " + std::to_string(n) + " matches with keyframe " +
            std::to_string(ref.f.seq) + ", need " + std::to_string(p.min_inliers);
    return e;
  }
  t = Clock::now();
  RefineOptions ro;
  ro.iterations = p.refine_iterations;
  ro.gate_sigma = p.refine_gate;
  ro.min_pairs = p.min_inliers;
  const RefineResult rr = refineMahalanobis(src, dst, cs, cd, m.inliers, m.T, ro);
  e.refine_ms = msSince(t);
  e.T_ref_cur = rr.T;
  e.inliers = static_cast<int>(rr.inliers.size());
  if (e.inliers < p.min_inliers || e.inliers < p.min_inlier_ratio * static_cast<double>(n)) {
    // Few pairs agree on one motion: a textureless or blank view, or flow that slid off.
    e.status = VoStatus::kRansacFailed;
    e.why = "refinement: " + std::to_string(e.inliers) + " inliers of " + std::to_string(n) + " pairs with keyframe " +
            std::to_string(ref.f.seq) + ", need " + std::to_string(p.min_inliers) + " and a fraction " +
            std::to_string(p.min_inlier_ratio);
    return e;
  }
  e.residual_rms_m = residualRms(src, dst, rr.inliers, rr.T);
  const MotionCovariance mc = motionCovariance(src, dst, cs, cd, rr.inliers, rr.T, ro.huber_sigma);
  e.cov_ok = mc.ok;
  e.cov = params_.cov_scale * mc.cov;  // the model's spread times the calibration (VoParams::cov_scale)
  e.pairs.reserve(rr.inliers.size());
  for (int k : rr.inliers) e.pairs.emplace_back(matches[k].prev, matches[k].cur);
  e.ok = true;
  return e;
}

void Odometry::refineAgain(const Reference& ref, const FrameFeatures& cur, const std::vector<Eigen::Matrix3d>& cov_cur,
                           Estimate* e) const {
  const size_t n = e->pairs.size();
  std::vector<Eigen::Vector3d> src(n), dst(n);
  std::vector<Eigen::Matrix3d> cs(n), cd(n);
  std::vector<int> idx(n);
  for (size_t k = 0; k < n; ++k) {
    src[k] = cur.points[e->pairs[k].second];
    dst[k] = ref.f.points[e->pairs[k].first];
    cs[k] = cov_cur[e->pairs[k].second];
    cd[k] = ref.cov[e->pairs[k].first];
    idx[k] = static_cast<int>(k);
  }
  RefineOptions ro;
  ro.iterations = std::max(2, params_.refine_iterations / 2);
  ro.gate_sigma = params_.refine_gate;
  ro.min_pairs = params_.min_inliers;
  const RefineResult rr = refineMahalanobis(src, dst, cs, cd, idx, e->T_ref_cur, ro);
  if (static_cast<int>(rr.inliers.size()) < params_.min_inliers) return;
  e->T_ref_cur = rr.T;
  e->residual_rms_m = residualRms(src, dst, rr.inliers, rr.T);
  const MotionCovariance mc = motionCovariance(src, dst, cs, cd, rr.inliers, rr.T, ro.huber_sigma);
  e->cov_ok = mc.ok;
  e->cov = params_.cov_scale * mc.cov;
}

void Odometry::setCovariance(FrameResult* r, const Estimate* e) {
  if (e) {
    r->cov_valid = e->cov_ok;
    r->cov_ref_cur = e->cov;
    cov_last_ok_ = e->cov_ok;
    cov_last_ = e->cov;
    return;
  }
  // Carried by the constant-velocity prior (or held): the error of the extrapolation grows with
  // the time since the last tracked frame, as from an unknown change of velocity of up to
  // kCarriedSpeed and kCarriedRate (one frame interval at least).
  const double dt_s = std::max(1.0 / 30.0, 1e-6 * static_cast<double>(r->utime - prev_utime_));
  Eigen::Matrix<double, 6, 1> q;
  q << Eigen::Vector3d::Constant(kCarriedSpeed * dt_s), Eigen::Vector3d::Constant(kCarriedRate * dt_s);
  r->cov_ref_cur = Eigen::Matrix<double, 6, 6>(q.array().square().matrix().asDiagonal());
  if (cov_last_ok_) r->cov_ref_cur += cov_last_;
  r->cov_valid = true;
}

FrameFeatures Odometry::trackFlow(Reference& kf, const FrameFeatures& cur, const Eigen::Isometry3d* T_kf_cur_pred,
                                  std::vector<Match>* pairs, std::vector<cv::Mat>* cur_pyramid,
                                  std::vector<std::pair<int, cv::Point2f>>* tracks2d) const {
  const VoParams& p = params_;
  const cv::Size win(p.flow_window_px, p.flow_window_px);
  if (kf.pyramid.empty()) cv::buildOpticalFlowPyramid(kf.f.grey, kf.pyramid, win, p.flow_levels);
  cv::buildOpticalFlowPyramid(cur.grey, *cur_pyramid, win, p.flow_levels);

  const int n = kf.f.size();
  std::vector<cv::Point2f> from(n), to(n);
  const Eigen::Isometry3d T_cur_kf = T_kf_cur_pred ? T_kf_cur_pred->inverse() : Eigen::Isometry3d::Identity();
  for (int i = 0; i < n; ++i) {
    from[i] = kf.f.keypoints[i].pt;
    to[i] = from[i];
    if (!T_kf_cur_pred) continue;
    // Seed with the predicted motion as a shift of the keyframe pixel (lens distortion barely
    // changes a shift).
    const Eigen::Vector3d q = T_cur_kf * kf.f.points[i];
    if (q.z() <= 0.05) continue;
    const Eigen::Vector2d shift = cam_.project(q) - cam_.project(kf.f.points[i]);
    to[i] = from[i] + cv::Point2f(static_cast<float>(shift.x()), static_cast<float>(shift.y()));
  }
  std::vector<uchar> ok;
  std::vector<float> err;
  const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
  if (n > 0)
    cv::calcOpticalFlowPyrLK(kf.pyramid, *cur_pyramid, from, to, ok, err, win, p.flow_levels, stop,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
  if (n > 0 && p.flow_check_px > 0) {
    std::vector<cv::Point2f> back = from;
    std::vector<uchar> ok_back;
    cv::calcOpticalFlowPyrLK(*cur_pyramid, kf.pyramid, to, back, ok_back, err, win, p.flow_levels, stop,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    const double bound2 = p.flow_check_px * p.flow_check_px;
    for (int i = 0; i < n; ++i) {
      const cv::Point2f d = back[i] - from[i];
      if (!ok_back[i] || d.dot(d) > bound2) ok[i] = 0;
    }
  }
  std::vector<cv::Point2f> px;
  std::vector<int> index;
  px.reserve(n);
  index.reserve(n);
  for (int i = 0; i < n; ++i)
    if (ok[i]) {
      px.push_back(to[i]);
      index.push_back(i);
    }
  if (tracks2d) {
    tracks2d->clear();
    tracks2d->reserve(px.size());
    for (size_t j = 0; j < px.size(); ++j) tracks2d->emplace_back(index[j], px[j]);
  }

  FrameFeatures out = cur.sameFrame();
  out.tau_a = kf.f.tau_a;
  std::vector<int> keep;
  liftWithDepth(px, cur.depth, cam_, p, &keep, &out.points);
  out.keypoints.reserve(keep.size());
  pairs->clear();
  pairs->reserve(keep.size());
  for (size_t j = 0; j < keep.size(); ++j) {
    const int i = index[keep[j]];
    cv::KeyPoint k = kf.f.keypoints[i];
    k.pt = px[keep[j]];
    out.keypoints.push_back(k);
    pairs->push_back({i, static_cast<int>(j), 0});
  }
  out.n_detected = n;
  return out;
}

Eigen::Isometry3d Odometry::anchorToMap(const Reference& k, MapRefs* map_io, int* anchors,
                                        std::vector<Reference::Link>* links, StageTimesMs* times) const {
  const VoParams& p = params_;
  const MapRefs& map = *map_io;
  *anchors = 0;
  links->clear();
  if (p.map_keyframes <= 0 || map.empty() || !k.f.has_detection || k.f.size() < p.min_inliers)
    return Eigen::Isometry3d::Identity();
  // Draws of their own, so that the frame's own stream does not depend on the map.
  std::mt19937_64 rng(frameSeed(p.seed ^ 0x6c6f63616c6d6170ULL, k.f.seq));
  std::vector<Eigen::Vector3d> src, dst;  // k's points, earlier keyframes' points in k's tracked frame
  std::vector<Eigen::Matrix3d> cs, cd;
  // The joint refinement starts from the anchor with the most inliers: the noise-weighted cost
  // is sharp (millimetre covariances), and the tracked pose can lie outside its basin.
  Eigen::Isometry3d T_start = Eigen::Isometry3d::Identity();
  int best_inliers = 0;
  for (const std::shared_ptr<const Reference>& jp : map) {
    const Reference& j = *jp;
    const Eigen::Isometry3d prior = j.T_world.inverse() * k.T_world;
    auto t = Clock::now();
    const std::vector<Match> matches = matcher_ ? matcher_(j.f, k.f, p.max_hamming) : crossCheckMatch(j.f, k.f, p.max_hamming);
    times->match += msSince(t);
    const Estimate e = estimatePairs(j, k.f, matches, k.cov, &prior, rng);
    times->ransac1 += e.msac_ms;
    times->refine += e.refine_ms;
    if (!e.ok || e.inliers < p.map_min_inliers) continue;
    // How far this keyframe would move k's camera centre from its tracked pose.
    const Eigen::Isometry3d moved = prior.inverse() * e.T_ref_cur;
    if (!(moved.translation().norm() <= p.map_max_correction_m)) continue;
    // dst in k's tracked camera frame: the refinement then solves a small motion near the
    // camera (a left perturbation about a far world origin would couple rotation and translation).
    const Eigen::Isometry3d T_k_j = prior.inverse();
    const Eigen::Matrix3d R = T_k_j.linear();
    if (p.map_adjust_iterations > 0) links->push_back({j.f.seq, e.pairs});  // only the window adjustment reads them
    for (const auto& [pj, pk] : e.pairs) {
      src.push_back(k.f.points[pk]);
      dst.push_back(T_k_j * j.f.points[pj]);
      cs.push_back(k.cov[pk]);
      cd.push_back(R * j.cov[pj] * R.transpose());
    }
    ++*anchors;
    if (e.inliers > best_inliers) {
      best_inliers = e.inliers;
      T_start = moved;
    }
  }
  if (*anchors == 0) return Eigen::Isometry3d::Identity();
  std::vector<int> idx(src.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  RefineOptions ro;
  ro.iterations = std::max(2, p.refine_iterations);
  ro.gate_sigma = p.refine_gate;
  ro.min_pairs = p.map_min_inliers;
  auto t = Clock::now();
  const RefineResult rr = refineMahalanobis(src, dst, cs, cd, idx, T_start, ro);
  times->refine += msSince(t);
  if (static_cast<int>(rr.inliers.size()) < p.map_min_inliers || !(rr.T.translation().norm() <= p.map_max_correction_m)) {
    *anchors = 0;
    links->clear();
    return Eigen::Isometry3d::Identity();
  }
  if (p.map_adjust_iterations <= 0) return rr.T;
  // The links keep the pairs the joint refinement kept (src was filled link by link, in order).
  {
    std::vector<char> kept(src.size(), 0);
    for (int i : rr.inliers) kept[i] = 1;
    size_t at = 0;
    for (Reference::Link& l : *links) {
      std::vector<std::pair<int, int>> in;
      for (const auto& pr : l.pairs)
        if (kept[at++]) in.push_back(pr);
      l.pairs = std::move(in);
    }
  }
  if (map.size() < 2) return rr.T;

  // Window adjustment: k and the map's keyframes over every link among them, the oldest held.
  t = Clock::now();
  const int n = static_cast<int>(map.size());
  std::vector<Eigen::Isometry3d> T(n + 1);
  std::vector<char> fixed(n + 1, 0);
  fixed[0] = 1;
  for (int i = 0; i < n; ++i) T[i] = map[i]->T_world;
  T[n] = orthonormalised(k.T_world * rr.T);
  auto nodeOf = [&](uint64_t seq) {
    for (int i = 0; i < n; ++i)
      if (map[i]->f.seq == seq) return i;
    return -1;
  };
  std::vector<PoseLink> pl;
  auto addLinks = [&](const Reference& v, int node) {
    for (const Reference::Link& l : v.links) {
      const int other = nodeOf(l.seq);
      if (other < 0 || other == node || l.pairs.empty()) continue;
      const Reference& o = *map[other];
      pl.push_back({other, node, &o.f.points, &o.cov, &v.f.points, &v.cov, l.pairs});
    }
  };
  for (int i = 0; i < n; ++i) addLinks(*map[i], i);
  addLinks(k, n);
  PoseAdjustOptions po;
  po.iterations = p.map_adjust_iterations;
  po.huber_sigma = RefineOptions{}.huber_sigma;
  adjustPoses(&T, fixed, pl, po);
  const Eigen::Isometry3d T_tracked_anchored = orthonormalised(k.T_world.inverse() * T[n]);
  times->refine += msSince(t);
  if (!T_tracked_anchored.matrix().allFinite() || !(T_tracked_anchored.translation().norm() <= p.map_max_correction_m))
    return rr.T;
  for (int i = 1; i < n; ++i) {
    auto moved = std::make_shared<Reference>(*map[i]);
    moved->T_world = orthonormalised(T[i]);
    (*map_io)[i] = std::move(moved);
  }
  return T_tracked_anchored;
}

Odometry::MapRefs Odometry::mapWithKeyframe() const {
  const size_t cap = static_cast<size_t>(std::max(0, params_.map_keyframes));
  MapRefs map = map_;
  if (kf_ && cap > 0 && kf_->f.has_detection && (map.empty() || map.back()->f.seq != kf_->f.seq)) {
    // Matching needs descriptors, points and covariances only.
    Reference old = *kf_;
    old.pyramid.clear();
    old.f.grey.release();
    old.f.depth.release();
    map.push_back(std::make_shared<const Reference>(std::move(old)));
  }
  while (map.size() > cap) map.pop_front();
  return map;
}

struct Odometry::PreparedKeyframe {
  uint64_t seq = 0;
  int params_version = 0;
  bool ok = false;        ///< enough keypoints with depth to serve as the keyframe
  size_t n_with_depth = 0;  ///< keypoints with depth (of the detection, before anchoring)
  bool detected = false;  ///< AKAZE ran for it here
  Reference k;            ///< selected, synchronised, with covariances; T_world the tracked pose
  Eigen::Isometry3d T_tracked_anchored = Eigen::Isometry3d::Identity();
  int anchors = 0;
  StageTimesMs times;
  MapRefs map;  ///< the local map it is adopted into (its keyframes' poses adjusted with k's)
  /// What AKAZE found (before selection by tau_a) and the settings it ran with: when new
  /// parameters arrive while the job runs and detect the same way, the due frame redoes only the
  /// selection and the anchoring.
  std::shared_ptr<const FrameFeatures> all;
  VoParams detected_with;
};

std::shared_ptr<const Odometry::PreparedKeyframe> Odometry::prepareKeyframe(const Pending& pk) const {
  auto out = std::make_shared<PreparedKeyframe>();
  out->seq = pk.f.seq;
  out->params_version = pk.params_version;
  out->map = pk.map;
  FrameFeatures f;
  if (pk.f.has_detection) {
    f = pk.f;
  } else {
    // At tau_a itself, not at detect_floor_tau: a keyframe's detection serves the odometry only
    // (the on-line tuner scores the frames process() detects), and the floor would triple the
    // keypoints a keyframe job describes and lifts.
    ++detections_;
    out->detected_with = keyframeDetectionParams();
    out->all = std::make_shared<const FrameFeatures>(detector_ ? detector_(pk.frame, out->detected_with)
                                                               : extractFeatures(pk.frame, cam_, out->detected_with));
    out->detected = true;
    f = *out->all;
    out->times.detect += out->all->detect_ms;
    out->times.depth += out->all->depth_ms;
  }
  out->n_with_depth = f.size();
  if (f.size() < params_.min_inliers) return out;
  // Moved to its capture time with the motion of its own frame.
  if (pk.velocity_dt_us > 0) syncDepth(f, pk.velocity, pk.velocity_dt_us);
  out->k.f = std::move(f);
  out->k.T_world = pk.T_world;
  out->k.cov = covariances(out->k.f);
  out->T_tracked_anchored = anchorToMap(out->k, &out->map, &out->anchors, &out->k.links, &out->times);
  out->ok = true;
  return out;
}

Odometry::KeyframeJob Odometry::keyframeJob() const {
  // A tuner's matcher (a cache shared with the caller) stays on this thread.
  if (!pending_ || provided_ || matcher_) return {};
  Pending pk = *pending_;
  pk.pyramid.clear();
  pk.params_version = params_version_;
  // A worker with this odometry's camera and parameters and no state: the job touches nothing here.
  auto w = std::make_shared<Odometry>(cam_, params_);
  w->detector_ = detector_;
  std::shared_ptr<const Odometry> worker = std::move(w);
  return [worker, pk = std::move(pk)]() { return worker->prepareKeyframe(pk); };
}

void Odometry::provideKeyframe(std::shared_ptr<const PreparedKeyframe> prepared) {
  // A result made under earlier parameters is kept too: its detection may still serve.
  if (pending_ && prepared && prepared->seq == pending_->f.seq && !provided_) {
    if (prepared->detected) ++detections_;
    provided_ = std::move(prepared);
  }
}

void Odometry::adoptKeyframe(Reference k, MapRefs map, const Eigen::Isometry3d& T_tracked_anchored, int anchors,
                             FrameResult* r, Eigen::Isometry3d* T_world_pred) {
  map_ = std::move(map);
  r->map_anchors = anchors;
  if (anchors > 0) {
    // The recent state was estimated from the same tracked chain as k: it moves with k, by the
    // world-frame correction D. Each pose is re-orthonormalised: Isometry3d::inverse() assumes an
    // exact rotation, and products of corrections would otherwise let rounding grow.
    const Eigen::Isometry3d anchored = orthonormalised(k.T_world * T_tracked_anchored);
    const Eigen::Isometry3d D = orthonormalised(anchored * k.T_world.inverse());
    k.T_world = anchored;
    T_world_last_ = orthonormalised(D * T_world_last_);
    T_world_prev_ = orthonormalised(D * T_world_prev_);
    if (T_world_pred) *T_world_pred = orthonormalised(D * *T_world_pred);
    if (depth_ref_) depth_ref_->T_world = orthonormalised(D * depth_ref_->T_world);
  }
  kf_ = std::move(k);
}

void Odometry::adoptKeyframeNow(Reference k, FrameResult* r, Eigen::Isometry3d* T_world_pred) {
  MapRefs map = mapWithKeyframe();
  int anchors = 0;
  std::vector<Reference::Link> links;
  const Eigen::Isometry3d T = anchorToMap(k, &map, &anchors, &links, &r->times);
  k.links = std::move(links);
  adoptKeyframe(std::move(k), std::move(map), T, anchors, r, T_world_pred);
}

void Odometry::startAtFirstKeyframe() {
  kf_->synced = false;
  prev_ = kf_;
  T_world_prev_ = kf_->T_world;
  prev_utime_ = kf_->f.utime;
  if (params_.depth_icp) depth_ref_ = DepthRef{kf_->f.seq, kf_->f.depth, kf_->T_world, nullptr};
}

void Odometry::adoptDueKeyframe(FrameResult* r, Eigen::Isometry3d* T_world_pred) {
  // The deferred keyframe is due: its detection (handed in, or made now), moved to its capture
  // time with the motion of its own frame.
  Pending pk = std::move(*pending_);
  pending_.reset();
  std::shared_ptr<const PreparedKeyframe> prep = std::move(provided_);
  provided_.reset();
  std::vector<cv::Mat> pyramid = std::move(pk.pyramid);
  if (!prep || prep->seq != pk.f.seq || prep->params_version != params_version_) {
    pk.params_version = params_version_;
    if (prep && prep->seq == pk.f.seq && prep->all && prep->detected_with.tau_a <= params_.tau_a &&
        sameDetection(prep->detected_with, keyframeDetectionParams())) {
      // Parameters changed while the job ran, and its detection (at a threshold no higher than
      // the new tau_a, same AKAZE settings) serves them: select and anchor again.
      const double detect_ms = prep->times.detect, depth_ms = prep->times.depth;
      pk.f = prep->detected_with.tau_a < params_.tau_a ? selectByResponse(*prep->all, params_.tau_a) : *prep->all;
      pk.f.detect_ms = prep->all->detect_ms;
      pk.f.depth_ms = prep->all->depth_ms;
      prep = prepareKeyframe(pk);
      r->times.detect += detect_ms;
      r->times.depth += depth_ms;
    } else {
      prep = prepareKeyframe(pk);
    }
  }
  MapRefs map = prep->map;
  r->times.detect += prep->times.detect;
  r->times.depth += prep->times.depth;
  r->times.match += prep->times.match;
  r->times.ransac1 += prep->times.ransac1;
  r->times.refine += prep->times.refine;
  if (prep->ok) {
    const bool first = !kf_;
    Reference k = prep->k;
    k.pyramid = std::move(pyramid);
    adoptKeyframe(std::move(k), std::move(map), prep->T_tracked_anchored, prep->anchors, r, T_world_pred);
    if (first) startAtFirstKeyframe();
    else prev_ = kf_;
    no_first_keyframe_why_.clear();
  } else if (!kf_) {
    // The candidate for the first keyframe had too few keypoints: the frames until one serves
    // have no reference, and say so (trackKeyframe reports them failed).
    no_first_keyframe_why_ = "no first keyframe yet: frame " + std::to_string(pk.f.seq) + " had " +
                             std::to_string(prep->n_with_depth) + " keypoints with depth, need " +
                             std::to_string(params_.min_inliers);
  }
}

bool Odometry::estimatePnp(const Reference& kf, const std::vector<std::pair<int, cv::Point2f>>& tracks,
                           const Eigen::Isometry3d& T_kf_cur_prior, Eigen::Isometry3d* T_kf_cur, int* inliers,
                           std::string* why) const {
  *inliers = 0;
  if (static_cast<int>(tracks.size()) < kPnpMinInliers) {
    *why = "PnP: " + std::to_string(tracks.size()) + " tracks, need " + std::to_string(kPnpMinInliers);
    return false;
  }
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  obj.reserve(tracks.size());
  img.reserve(tracks.size());
  for (const auto& [i, px] : tracks) {
    const Eigen::Vector3d& q = kf.f.points[i];
    obj.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()));
    img.push_back(px);
  }
  const cv::Matx33d K(cam_.fx, 0, cam_.cx, 0, cam_.fy, cam_.cy, 0, 0, 1);
  std::vector<double> dist;
  if (cam_.hasDistortion()) dist.assign(cam_.distortion.begin(), cam_.distortion.end());
  // Rotation and translation of kf points into the current camera: T_cur_kf, seeded by the prior.
  const Eigen::Isometry3d T_cur_kf = T_kf_cur_prior.inverse();
  const Eigen::AngleAxisd aa(T_cur_kf.linear());
  const Eigen::Vector3d rv = aa.angle() * aa.axis();
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << rv.x(), rv.y(), rv.z());
  cv::Mat tvec = (cv::Mat_<double>(3, 1) << T_cur_kf.translation().x(), T_cur_kf.translation().y(), T_cur_kf.translation().z());
  std::vector<int> in;
  const bool ok = cv::solvePnPRansac(obj, img, K, dist, rvec, tvec, true, kPnpIterations, kPnpReprojectionPx, 0.99, in,
                                     cv::SOLVEPNP_ITERATIVE);
  *inliers = static_cast<int>(in.size());
  const int need = std::max(kPnpMinInliers, static_cast<int>(std::ceil(kPnpMinInlierRatio * tracks.size())));
  if (!ok || *inliers < need) {
    *why = "PnP: " + std::to_string(*inliers) + " of " + std::to_string(tracks.size()) + " tracks agree, need " + std::to_string(need);
    return false;
  }
  std::vector<cv::Point3f> obj_in;
  std::vector<cv::Point2f> img_in;
  for (int k : in) {
    obj_in.push_back(obj[k]);
    img_in.push_back(img[k]);
  }
  cv::solvePnPRefineLM(obj_in, img_in, K, dist, rvec, tvec);
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (r.norm() > 0) T.linear() = Eigen::AngleAxisd(r.norm(), r / r.norm()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  *T_kf_cur = orthonormalised(T.inverse());
  return true;
}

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
