// The keyframe method's local map: anchoring a new keyframe to the earlier ones and the window adjustment.
#include "core/odometry.hpp"
#include "core/stopwatch.hpp"

#include "core/robust_motion.hpp"

#include <chrono>
#include <random>

namespace rgbdvo {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

Eigen::Isometry3d Odometry::anchorToMap(const Reference& k, MapRefs* map_io, int* anchors,
                                        std::vector<Reference::Link>* links, StageTimesMs* times) const {
  const VoParams& p = params_;
  *anchors = 0;
  links->clear();
  if (p.map_keyframes <= 0 || map_io->empty() || !k.f.has_detection || k.f.size() < p.min_inliers)
    return Eigen::Isometry3d::Identity();
  // k refined jointly on the points of the earlier keyframes that anchor it.
  const Eigen::Isometry3d T_joint = refineOnMap(k, *map_io, anchors, links, times);
  if (*anchors == 0 || p.map_adjust_iterations <= 0 || map_io->size() < 2) return T_joint;
  // Then the window adjustment over every link among k and the map's keyframes.
  return adjustWindow(k, T_joint, map_io, times);
}

Eigen::Isometry3d Odometry::refineOnMap(const Reference& k, const MapRefs& map, int* anchors,
                                        std::vector<Reference::Link>* links, StageTimesMs* times) const {
  const VoParams& p = params_;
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
  if (p.map_adjust_iterations > 0) {
    // The links keep the pairs the joint refinement kept (src was filled link by link, in order).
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
  return rr.T;
}

Eigen::Isometry3d Odometry::adjustWindow(const Reference& k, const Eigen::Isometry3d& T_joint, MapRefs* map_io,
                                         StageTimesMs* times) const {
  // k and the map's keyframes over every link among them, the oldest held.
  const VoParams& p = params_;
  const MapRefs& map = *map_io;
  const auto t = Clock::now();
  const int n = static_cast<int>(map.size());
  std::vector<Eigen::Isometry3d> T(n + 1);
  std::vector<char> fixed(n + 1, 0);
  fixed[0] = 1;
  for (int i = 0; i < n; ++i) T[i] = map[i]->T_world;
  T[n] = orthonormalised(k.T_world * T_joint);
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
    return T_joint;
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

}  // namespace rgbdvo
