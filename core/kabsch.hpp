/// Closed-form rigid alignment (Kabsch / Horn with SVD) and the two-loop RANSAC of the paper.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <vector>

namespace rgbdvo {

/// Least-squares rigid motion T with T * src[i] ~ dst[i] over the pairs listed in `idx` (all
/// when empty). Needs >= 3 non-collinear pairs; returns false (T untouched) otherwise.
/// Reflections are corrected (det R = +1).
bool kabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
            const std::vector<int>& idx, Eigen::Isometry3d* T);

/// One RANSAC loop of the paper: draw 3 pairs, fit Kabsch, count pairs with
/// |T * src - dst| < d; accept the first candidate whose inlier ratio (inliers / pairs tested)
/// reaches `min_ratio`. After `draws` failed draws, d *= growth and the loop goes on, at most
/// `max_raises` times.
struct RansacOptions {
  double threshold_m = 0.03;
  double min_ratio = 0.8;
  int draws = 100;
  double growth = 1.5;
  int max_raises = 12;
};

struct RansacResult {
  bool ok = false;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  ///< candidate maps src into dst
  std::vector<int> inliers;      ///< indices into the input pairs
  double threshold_m = 0;        ///< threshold in force when the candidate was accepted
  int raises = 0;                ///< how often the threshold was raised
  int draws_total = 0;
};

/// Runs the loop over the pairs `idx` (indices into src/dst). Deterministic for a given rng state.
RansacResult ransacKabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                          const std::vector<int>& idx, const RansacOptions& opt, std::mt19937_64& rng);

/// Root-mean-square of |T * src[i] - dst[i]| over idx, metres.
double residualRms(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                   const std::vector<int>& idx, const Eigen::Isometry3d& T);

}  // namespace rgbdvo
