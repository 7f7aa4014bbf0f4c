/// Motion estimation for the keyframe method: RGB-D point noise, MSAC over 3-pair Kabsch
/// hypotheses, and a noise-weighted (Mahalanobis) Gauss-Newton refinement.
///
/// Noise model of a back-projected keypoint p (camera frame, z forward): lateral error from
/// the keypoint's localisation in the image, sigma_l = z * sigma_px / f, and axial error from
/// the depth sensor, sigma_a = k z^2 (Kinect: k ~ 1.4e-3 / m). Its covariance is
/// C = sigma_l^2 (I - d d^T) + sigma_a^2 d d^T with d = p / |p| the viewing ray: a needle along
/// the ray that grows with z^2. A 3-D error weighted by the inverse of R C_cur R^T + C_ref is
/// what a reprojection error in pixels measures laterally, with the depth error kept but
/// down-weighted as the sensor's noise says.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <random>
#include <vector>

namespace rgbdvo {

/// Covariance of a back-projected point (see the header comment), metres^2.
Eigen::Matrix3d pointCovariance(const Eigen::Vector3d& p, double sigma_px, double focal_px, double depth_k);

struct MsacOptions {
  double threshold_sigma = 3.0;  ///< inlier bound on |T src - dst| / sigma_pair
  int max_iterations = 300;      ///< hypotheses at most
  double confidence = 0.999;     ///< adaptive stop: enough draws for this chance of one all-inlier sample
  int local_iterations = 3;      ///< Kabsch refits on the best hypothesis' inliers (LO step)
};

struct MsacResult {
  bool ok = false;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  ///< maps src into dst
  std::vector<int> inliers;  ///< indices into src/dst
  double cost = 0;           ///< MSAC cost: sum of min(e^2 / s^2, c^2)
  int iterations = 0;        ///< hypotheses drawn
  bool prior_best = false;   ///< the caller's prior scored best before the LO step
};

/// MSAC: draws 3 pairs, fits Kabsch, scores every pair by its truncated squared error
/// normalised by `var_pair[i]` (the pair's variance, m^2), keeps the best hypothesis (lowest
/// cost), optionally competing with `prior`, then refits it on its inliers. Deterministic for a
/// given rng state. ok = false with fewer than 3 pairs or no non-degenerate hypothesis.
MsacResult msacKabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                      const std::vector<double>& var_pair, const MsacOptions& opt, std::mt19937_64& rng,
                      const Eigen::Isometry3d* prior = nullptr);

struct RefineOptions {
  int iterations = 10;     ///< Gauss-Newton iterations in all (half before the gate, half after)
  double gate_sigma = 3.0; ///< pairs with a Mahalanobis error above this are dropped after the first half
  double huber_sigma = 2.0;///< Huber weight bound on the Mahalanobis error
  int min_pairs = 6;       ///< fewer survivors of the gate: keep the pre-gate estimate
};

struct RefineResult {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  std::vector<int> inliers;     ///< the pairs of the last iterations
  double mahalanobis_rms = 0;   ///< RMS Mahalanobis error over `inliers` (about sqrt(3) for a perfect noise model)
  int iterations = 0;
};

/// Minimises sum_i huber(r_i^T (R C_src,i R^T + C_dst,i)^-1 r_i), r_i = R src_i + t - dst_i,
/// over the pairs `idx`, from T0, by Gauss-Newton on SE(3) (left perturbation).
RefineResult refineMahalanobis(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                               const std::vector<Eigen::Matrix3d>& cov_src, const std::vector<Eigen::Matrix3d>& cov_dst,
                               const std::vector<int>& idx, const Eigen::Isometry3d& T0, const RefineOptions& opt);

/// Covariance of a refined motion T (maps src into dst), from the Gauss-Newton normal equations of
/// the cost refineMahalanobis minimises, evaluated at T over the pairs `idx` (its final inliers).
///
/// Tangent convention: left perturbation, ordered [translation; rotation]. The true motion is
/// T_true = D(delta) * T with delta = [rho; phi], D = (rotation exp([phi]x) about the origin of
/// dst's frame, then translation rho), the parameterisation of the refinement's steps. An
/// estimate's error is therefore delta = [ (T_true T^-1).translation ; log((T_true T^-1).rotation) ].
///
/// With J_i = d r_i / d delta = [I, -[T src_i]x], W_i = (R C_src,i R^T + C_dst,i)^-1 and the Huber
/// weights w_i of the refinement: A = sum w_i J_i^T W_i J_i, B = sum w_i^2 J_i^T W_i J_i and the
/// covariance is the sandwich A^-1 B A^-1 (A^-1 when every weight is 1). Directions of A whose
/// eigenvalue is below `weak_ratio` times the largest are weak (the pairs barely constrain them:
/// collinear points, a few pairs): their inverse is left out of the sandwich and the variance
/// `weak_variance` (m^2 or rad^2) is put along them instead, so the result stays symmetric
/// positive definite and says "unknown" there.
struct MotionCovariance {
  bool ok = false;  ///< false with fewer than 3 pairs or a non-finite information
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Zero();
  int weak_directions = 0;  ///< eigen-directions inflated
  double eigen_ratio = 0;   ///< smallest / largest eigenvalue of A
};
MotionCovariance motionCovariance(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                                  const std::vector<Eigen::Matrix3d>& cov_src, const std::vector<Eigen::Matrix3d>& cov_dst,
                                  const std::vector<int>& idx, const Eigen::Isometry3d& T, double huber_sigma,
                                  double weak_ratio = 1e-4, double weak_variance = 1.0);

/// The covariance of a motion T with covariance `cov` (convention of MotionCovariance) expressed
/// for A T A^-1 (the same motion seen in another frame, e.g. the body's): Ad_A cov Ad_A^T with
/// Ad_A = [[R_A, [t_A]x R_A], [0, R_A]].
Eigen::Matrix<double, 6, 6> conjugateCovariance(const Eigen::Matrix<double, 6, 6>& cov, const Eigen::Isometry3d& A);

/// The error of an estimate T against the truth in the convention of MotionCovariance:
/// [ (T_true T^-1).translation ; log((T_true T^-1).rotation) ].
Eigen::Matrix<double, 6, 1> motionError(const Eigen::Isometry3d& T_true, const Eigen::Isometry3d& T);

/// One view pair of a pose adjustment: points of view `a` matched to points of view `b`, each
/// in its own camera frame with its covariance (the vectors outlive the call).
struct PoseLink {
  int a = 0, b = 0;
  const std::vector<Eigen::Vector3d>* points_a = nullptr;
  const std::vector<Eigen::Matrix3d>* cov_a = nullptr;
  const std::vector<Eigen::Vector3d>* points_b = nullptr;
  const std::vector<Eigen::Matrix3d>* cov_b = nullptr;
  std::vector<std::pair<int, int>> pairs;  ///< (index in a, index in b)
};

struct PoseAdjustOptions {
  int iterations = 5;
  double huber_sigma = 2.0;  ///< Huber weight bound on the Mahalanobis error
};

/// Adjusts the world poses `T_world` of several views together: minimises, over every linked
/// pair, huber(r^T (R_a C_a R_a^T + R_b C_b R_b^T)^-1 r) with r = T_a p_a - T_b p_b, by
/// Gauss-Newton on SE(3) (right perturbation, the views flagged in `fixed` held). A group of
/// views linked to no held view keeps its first view where it is (a view without links stays). Returns the RMS Mahalanobis error at the end (0 without pairs).
double adjustPoses(std::vector<Eigen::Isometry3d>* T_world, const std::vector<char>& fixed,
                   const std::vector<PoseLink>& links, const PoseAdjustOptions& opt);

/// T^s for a relative motion T (rotation angle and translation scaled by s): the constant-velocity
/// extrapolation over s frame intervals.
Eigen::Isometry3d scaleMotion(const Eigen::Isometry3d& T, double s);

}  // namespace rgbdvo
