// The paper's method (VoParams::method paper): frame-to-frame matching, two RANSAC loops, Kabsch.
#include "core/odometry.hpp"
#include "core/stopwatch.hpp"

#include "core/kabsch.hpp"

#include <chrono>
#include <random>

namespace rgbdvo {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

FrameResult Odometry::paperFirstFrame(FrameFeatures cur, FrameResult& r) {
  const VoParams& p = params_;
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

FrameResult Odometry::paperFailure(FrameFeatures& cur, FrameResult& r, VoStatus s, std::string why) {
  const VoParams& p = params_;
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
}

FrameResult Odometry::track(FrameFeatures cur, FrameResult r) {
  const VoParams& p = params_;
  r.n_detected = cur.n_detected;
  r.n_with_depth = cur.size();
  r.T_ref_cur.setIdentity();
  r.T_world_cur = T_world_ref_;

  if (!ref_) return paperFirstFrame(std::move(cur), r);
  r.ref_seq = ref_->seq;

  auto fail = [&](VoStatus s, std::string why) { return paperFailure(cur, r, s, std::move(why)); };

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

}  // namespace rgbdvo
