// The keyframe method's motion estimates: point covariances, depth synchronisation, MSAC and
// noise-weighted refinement on matched or tracked pairs, optical-flow tracking and PnP.
#include "core/odometry.hpp"
#include "core/stopwatch.hpp"

#include "core/kabsch.hpp"
#include "core/robust_motion.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/video/tracking.hpp>

#include <chrono>

namespace rgbdvo {

namespace {
using Clock = std::chrono::steady_clock;
// A pose carried by the motion prior: the velocity may have changed by up to this much since the
// last tracked frame (1 sigma; a hand-held camera's), m/s and rad/s.
constexpr double kCarriedSpeed = 0.5;
constexpr double kCarriedRate = 1.0;
// PnP fallback (frames without depth): RANSAC iterations, reprojection bound, pixels, and the
// tracks that must agree (at least this many, and this fraction of them).
constexpr int kPnpIterations = 100;
constexpr float kPnpReprojectionPx = 2.0f;
constexpr int kPnpMinInliers = 15;
constexpr double kPnpMinInlierRatio = 0.5;
}  // namespace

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

}  // namespace rgbdvo
