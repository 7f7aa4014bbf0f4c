#include "core/robust_motion.hpp"

#include "core/kabsch.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

namespace rgbdvo {

Eigen::Matrix3d pointCovariance(const Eigen::Vector3d& p, double sigma_px, double focal_px, double depth_k) {
  const double z = std::max(p.z(), 1e-3);
  const double sl = z * sigma_px / focal_px;
  // A floor of half a millimetre keeps near points from dominating on depth quantisation alone.
  const double sa = std::max(depth_k * z * z, 5e-4);
  const Eigen::Vector3d d = p.normalized();
  return sl * sl * Eigen::Matrix3d::Identity() + (sa * sa - sl * sl) * d * d.transpose();
}

namespace {

// Truncated, normalised cost of T over all pairs; stops early once above `bound`.
double msacCost(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                const std::vector<double>& var, const Eigen::Isometry3d& T, double c2, double bound) {
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  double cost = 0;
  for (size_t i = 0; i < src.size(); ++i) {
    cost += std::min((R * src[i] + t - dst[i]).squaredNorm() / var[i], c2);
    if (cost >= bound) return cost;
  }
  return cost;
}

std::vector<int> inliersOf(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                           const std::vector<double>& var, const Eigen::Isometry3d& T, double c2) {
  std::vector<int> in;
  in.reserve(src.size());
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  for (size_t i = 0; i < src.size(); ++i)
    if ((R * src[i] + t - dst[i]).squaredNorm() / var[i] < c2) in.push_back(static_cast<int>(i));
  return in;
}

}  // namespace

MsacResult msacKabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                      const std::vector<double>& var, const MsacOptions& opt, std::mt19937_64& rng,
                      const Eigen::Isometry3d* prior) {
  MsacResult res;
  const int n = static_cast<int>(src.size());
  if (n < 3 || dst.size() != src.size() || var.size() != src.size()) return res;
  const double c2 = opt.threshold_sigma * opt.threshold_sigma;
  double best = std::numeric_limits<double>::infinity();
  Eigen::Isometry3d bestT = Eigen::Isometry3d::Identity();
  if (prior) {
    best = msacCost(src, dst, var, *prior, c2, best);
    bestT = *prior;
    res.prior_best = true;
    res.ok = true;
  }
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<int> three(3);
  double needed = opt.max_iterations;
  const double log_fail = std::log(1.0 - opt.confidence);
  for (int it = 0; it < opt.max_iterations && it < needed; ++it) {
    ++res.iterations;
    int a = pick(rng), b = pick(rng), c = pick(rng);
    while (b == a) b = pick(rng);
    while (c == a || c == b) c = pick(rng);
    three[0] = a;
    three[1] = b;
    three[2] = c;
    Eigen::Isometry3d T;
    if (!kabsch(src, dst, three, &T)) continue;
    const double cost = msacCost(src, dst, var, T, c2, best);
    if (cost < best) {
      best = cost;
      bestT = T;
      res.ok = true;
      res.prior_best = false;
      const double w = static_cast<double>(inliersOf(src, dst, var, T, c2).size()) / n;
      const double p_good = w * w * w;
      if (p_good >= 1.0) needed = 0;
      else if (p_good > 0) needed = std::min<double>(opt.max_iterations, log_fail / std::log(1.0 - p_good));
    }
  }
  if (!res.ok) return res;
  // Local optimisation: refit on the inliers while the cost drops.
  std::vector<int> in = inliersOf(src, dst, var, bestT, c2);
  for (int k = 0; k < opt.local_iterations && in.size() >= 3; ++k) {
    Eigen::Isometry3d T;
    if (!kabsch(src, dst, in, &T)) break;
    const double cost = msacCost(src, dst, var, T, c2, std::numeric_limits<double>::infinity());
    if (!(cost < best)) break;
    best = cost;
    bestT = T;
    in = inliersOf(src, dst, var, T, c2);
  }
  res.T = bestT;
  res.cost = best;
  res.inliers = std::move(in);
  return res;
}

namespace {

// Gauss-Newton steps over `idx`; returns the RMS Mahalanobis error at the final estimate.
double gaussNewton(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                   const std::vector<Eigen::Matrix3d>& cs, const std::vector<Eigen::Matrix3d>& cd,
                   const std::vector<int>& idx, double huber, int iterations, Eigen::Isometry3d* T, int* done) {
  for (int it = 0; it < iterations; ++it) {
    const Eigen::Matrix3d R = T->linear();
    const Eigen::Vector3d t = T->translation();
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (int i : idx) {
      const Eigen::Vector3d q = R * src[i] + t;
      const Eigen::Vector3d r = q - dst[i];
      const Eigen::Matrix3d W = (R * cs[i] * R.transpose() + cd[i]).inverse();
      const double m = std::sqrt(std::max(r.dot(W * r), 0.0));
      const double w = m <= huber ? 1.0 : huber / m;
      // d r / d(omega, v) for T <- exp(omega, v) T: [-[q]x, I].
      Eigen::Matrix<double, 3, 6> J;
      J << 0, q.z(), -q.y(), 1, 0, 0,
          -q.z(), 0, q.x(), 0, 1, 0,
          q.y(), -q.x(), 0, 0, 0, 1;
      const Eigen::Matrix<double, 6, 3> JtW = J.transpose() * (w * W);
      H += JtW * J;
      g += JtW * r;
    }
    const Eigen::Matrix<double, 6, 1> delta = -H.ldlt().solve(g);
    if (!delta.allFinite()) break;
    const Eigen::Vector3d om = delta.head<3>();
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    const double angle = om.norm();
    if (angle > 1e-15) step.linear() = Eigen::AngleAxisd(angle, om / angle).toRotationMatrix();
    step.translation() = delta.tail<3>();
    *T = step * *T;
    ++*done;
    if (angle < 1e-10 && delta.tail<3>().norm() < 1e-9) break;
  }
  const Eigen::Matrix3d R = T->linear();
  double s = 0;
  for (int i : idx) {
    const Eigen::Vector3d r = R * src[i] + T->translation() - dst[i];
    s += r.dot((R * cs[i] * R.transpose() + cd[i]).inverse() * r);
  }
  return idx.empty() ? 0.0 : std::sqrt(s / static_cast<double>(idx.size()));
}

}  // namespace

RefineResult refineMahalanobis(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                               const std::vector<Eigen::Matrix3d>& cov_src, const std::vector<Eigen::Matrix3d>& cov_dst,
                               const std::vector<int>& idx, const Eigen::Isometry3d& T0, const RefineOptions& opt) {
  RefineResult res;
  res.T = T0;
  res.inliers = idx;
  if (opt.iterations <= 0 || static_cast<int>(idx.size()) < 3) return res;
  const int first = std::max(1, opt.iterations / 2);
  res.mahalanobis_rms = gaussNewton(src, dst, cov_src, cov_dst, idx, opt.huber_sigma, first, &res.T, &res.iterations);
  // Gate on the Mahalanobis error, then refine again on the survivors.
  std::vector<int> kept;
  kept.reserve(idx.size());
  const Eigen::Matrix3d R = res.T.linear();
  const double g2 = opt.gate_sigma * opt.gate_sigma;
  for (int i : idx) {
    const Eigen::Vector3d r = R * src[i] + res.T.translation() - dst[i];
    if (r.dot((R * cov_src[i] * R.transpose() + cov_dst[i]).inverse() * r) < g2) kept.push_back(i);
  }
  if (static_cast<int>(kept.size()) < std::max(opt.min_pairs, 3)) return res;
  Eigen::Isometry3d T = res.T;
  int done = res.iterations;
  const double rms = gaussNewton(src, dst, cov_src, cov_dst, kept, opt.huber_sigma, std::max(1, opt.iterations - first), &T, &done);
  if (!T.matrix().allFinite()) return res;
  res.T = T;
  res.iterations = done;
  res.mahalanobis_rms = rms;
  res.inliers = std::move(kept);
  return res;
}

Eigen::Isometry3d scaleMotion(const Eigen::Isometry3d& T, double s) {
  const Eigen::AngleAxisd aa(T.linear());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::AngleAxisd(aa.angle() * s, aa.axis()).toRotationMatrix();
  out.translation() = T.translation() * s;
  return out;
}

}  // namespace rgbdvo
