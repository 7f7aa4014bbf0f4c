/// Trajectory metrics: timestamp association, ATE after SE(3) alignment, RPE over a frame or a
/// time delta. Figures match evo 1.38 (`evo_ape -a`, `evo_rpe --delta N --delta_unit f`) and
/// TUM's evaluate_rpe.py `--fixed_delta` pair selection; see core/README_metrics.md.
///
/// Poses are camera-to-world (`T_world_cam`), times in seconds, distances in metres, angles in
/// degrees. Eigen only, no I/O. Every function also has a form that writes into caller-owned
/// results and a MetricsWorkspace, so a tuner evaluating thousands of candidates does not
/// allocate once the buffers have grown.
#pragma once

#include "rgbdvo/core/trajectory.hpp"

#include <Eigen/Geometry>
#include <cstddef>
#include <utility>
#include <vector>

namespace rgbdvo {

/// Index pairs (gt index, est index).
using IndexPairs = std::vector<std::pair<size_t, size_t>>;

/// evo's association (evo.core.sync.associate_trajectories, no offset): every pose of the
/// SHORTER trajectory (the estimate, usually) is matched to the pose of the longer one whose
/// stamp is nearest (first index on ties), kept when |dt| <= max_dt_s. Pairs come in the order of
/// the shorter trajectory; an index of the longer one may repeat (as in evo). Inputs need not be
/// sorted (sorted input is searched in O(log n), unsorted in O(n) per pose).
IndexPairs associate(const Trajectory& gt, const Trajectory& est, double max_dt_s = 0.02);
void associate(const Trajectory& gt, const Trajectory& est, double max_dt_s, IndexPairs& out);

/// TUM associate.py's one-to-one greedy association of two stamp lists: every pair with
/// |a - b| < max_dt_s (strict) is a candidate; candidates are taken in increasing |a - b| (ties:
/// smaller a, then smaller b), each stamp used at most once; the result is sorted by a. Returns
/// index pairs (index into a, index into b). Used by the TUM driver for rgb/depth.
IndexPairs associateGreedy(const std::vector<double>& a_s, const std::vector<double>& b_s,
                           double max_dt_s = 0.02);

/// Absolute trajectory error after aligning the estimate to the ground truth with the rigid
/// SE(3) transform (Umeyama/Horn, no scale) that minimises the position residuals.
struct AteResult {
  double rmse_m = 0, mean_m = 0, median_m = 0, min_m = 0, max_m = 0;  ///< translation error stats
  double rot_rmse_deg = 0;  ///< RMSE of the angle of T_gt^-1 * T_gt_est * T_est (evo --pose_relation angle_deg)
  size_t matched = 0;       ///< associated pose pairs used
  Eigen::Isometry3d T_gt_est = Eigen::Isometry3d::Identity();  ///< maps estimate-world points into gt-world
  std::vector<double> errors_m;  ///< per matched pair, in association order
  std::vector<double> t_s;       ///< estimate stamp of each matched pair
  IndexPairs pairs;              ///< (gt index, est index) of each matched pair
};

/// Which relative error a pose pair (i, j) yields; G = ground truth, P = estimate.
enum class RpeError {
  kPaper,      ///< E = (G_i^-1 G_j)^-1 (P_i^-1 P_j): TUM RGB-D paper eq. 1, the seed paper eq. 3, evo
  kTumScript,  ///< E = (P_i^-1 P_j) (G_i^-1 G_j)^-1: what TUM's evaluate_rpe.py computes. Same
               ///< rotation angle; the translation differs at second order (|t_G| x rotation error)
};

/// Relative pose error: translation error |t(E)| in metres, rotation error angle(R(E)) in degrees.
struct RpeResult {
  double trans_rmse_m = 0, rot_rmse_deg = 0, trans_mean_m = 0, trans_max_m = 0;
  double rot_mean_deg = 0, rot_max_deg = 0;
  size_t pairs = 0;                    ///< pose pairs evaluated
  std::vector<double> trans_errors_m;  ///< per pair
  std::vector<double> rot_errors_deg;  ///< per pair
  std::vector<double> t_s;             ///< estimate stamp of the first pose of each pair
};

/// Reusable scratch buffers (no state between calls besides capacity).
struct MetricsWorkspace {
  IndexPairs pairs;
  std::vector<double> sorted;
  std::vector<size_t> order;
  std::vector<double> stamps;
};

/// ATE. Throws std::invalid_argument when fewer than 3 poses associate (the message gives both
/// sizes, both time ranges and max_dt).
AteResult computeAte(const Trajectory& gt, const Trajectory& est, double max_dt_s = 0.02);
/// Same, into `out` (its vectors keep their capacity). `per_pose` false leaves errors_m, t_s and
/// pairs empty (median is still computed).
void computeAte(const Trajectory& gt, const Trajectory& est, double max_dt_s, AteResult& out,
                MetricsWorkspace& ws, bool per_pose = true);

/// Only the rigid alignment of the associated positions (T_gt_est). Throws like computeAte.
Eigen::Isometry3d alignSe3(const Trajectory& gt, const Trajectory& est, double max_dt_s = 0.02);

/// RPE over a frame delta, as `evo_rpe --delta N --delta_unit f`: the associated pairs form a
/// synchronised sequence; with all_pairs false (evo's default) pairs are (0,N), (N,2N), ...;
/// with all_pairs true (evo --all_pairs) every (k, k+N). Throws std::invalid_argument when fewer
/// than 3 poses associate, delta_frames < 1, or no pair fits.
RpeResult computeRpeFrames(const Trajectory& gt, const Trajectory& est, int delta_frames,
                           double max_dt_s = 0.02, bool all_pairs = false, RpeError error = RpeError::kPaper);
void computeRpeFrames(const Trajectory& gt, const Trajectory& est, int delta_frames, double max_dt_s,
                      bool all_pairs, RpeError error, RpeResult& out, MetricsWorkspace& ws, bool per_pose = true);

/// RPE over a time delta, as TUM evaluate_rpe.py --fixed_delta --delta_unit s: estimate poses
/// in time order; for each i the estimate pose j whose stamp is nearest t_i + delta_s, dropping
/// the pair when j is the last pose (TUM's rule: the target is past the end) or j == i; a pair
/// counts when both poses have a ground-truth pose within max_dt_s (nearest stamp). No random
/// subsampling. Throws std::invalid_argument when fewer than 3 poses associate, delta_s <= 0,
/// or no pair fits.
/// With RpeError::kTumScript and max_dt_s = 2 x the median ground-truth interval (0.02 s for TUM's
/// 100 Hz ground truth) the figures are those of evaluate_rpe.py --fixed_delta --delta_unit s
/// --max_pairs 0.
RpeResult computeRpeSeconds(const Trajectory& gt, const Trajectory& est, double delta_s = 1.0,
                            double max_dt_s = 0.02, RpeError error = RpeError::kPaper);
void computeRpeSeconds(const Trajectory& gt, const Trajectory& est, double delta_s, double max_dt_s,
                       RpeError error, RpeResult& out, MetricsWorkspace& ws, bool per_pose = true);

/// Rotation angle of R in degrees, in [0, 180], accurate near 0 (atan2 form).
double rotationAngleDeg(const Eigen::Matrix3d& R);

}  // namespace rgbdvo
