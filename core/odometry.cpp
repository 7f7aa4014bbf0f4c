// Odometry facade: construction, parameters, reset, process() and the detection it runs.
#include "core/odometry.hpp"
#include "core/stopwatch.hpp"

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <stdexcept>

namespace rgbdvo {

namespace {
using Clock = std::chrono::steady_clock;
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

}  // namespace rgbdvo
