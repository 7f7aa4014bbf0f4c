#include "core/robust_motion.hpp"

#include "core/kabsch.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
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

// The rigid motion of a Gauss-Newton step: rotation exp(omega), translation v.
Eigen::Isometry3d stepMotion(const Eigen::Vector3d& omega, const Eigen::Vector3d& v) {
  Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
  const double angle = omega.norm();
  if (angle > 1e-15) step.linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
  step.translation() = v;
  return step;
}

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
    const double angle = om.norm();
    *T = stepMotion(om, delta.tail<3>()) * *T;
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

MotionCovariance motionCovariance(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                                  const std::vector<Eigen::Matrix3d>& cov_src, const std::vector<Eigen::Matrix3d>& cov_dst,
                                  const std::vector<int>& idx, const Eigen::Isometry3d& T, double huber_sigma,
                                  double weak_ratio, double weak_variance) {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  MotionCovariance out;
  if (idx.size() < 3) return out;
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  Mat6 A = Mat6::Zero(), B = Mat6::Zero();
  for (int i : idx) {
    const Eigen::Vector3d q = R * src[i] + t;
    const Eigen::Vector3d r = q - dst[i];
    const Eigen::Matrix3d W = (R * cov_src[i] * R.transpose() + cov_dst[i]).inverse();
    const double m = std::sqrt(std::max(r.dot(W * r), 0.0));
    const double w = m <= huber_sigma ? 1.0 : huber_sigma / m;
    // d r / d[rho; phi] for T <- D(rho, phi) T: [I, -[q]x].
    Eigen::Matrix<double, 3, 6> J;
    J << 1, 0, 0, 0, q.z(), -q.y(),
        0, 1, 0, -q.z(), 0, q.x(),
        0, 0, 1, q.y(), -q.x(), 0;
    const Mat6 JtWJ = J.transpose() * W * J;
    A += w * JtWJ;
    B += w * w * JtWJ;
  }
  if (!A.allFinite() || !B.allFinite()) return out;
  A = 0.5 * (A + A.transpose());
  const Eigen::SelfAdjointEigenSolver<Mat6> es(A);
  if (es.info() != Eigen::Success) return out;
  const Eigen::Matrix<double, 6, 1> lambda = es.eigenvalues();  // ascending
  const double largest = lambda(5);
  if (!(largest > 0)) return out;
  out.eigen_ratio = std::max(lambda(0), 0.0) / largest;
  Eigen::Matrix<double, 6, 1> inv = Eigen::Matrix<double, 6, 1>::Zero();
  for (int k = 0; k < 6; ++k) {
    if (lambda(k) > weak_ratio * largest) inv(k) = 1.0 / lambda(k);
    else ++out.weak_directions;
  }
  const Mat6& V = es.eigenvectors();
  const Mat6 Ainv = V * inv.asDiagonal() * V.transpose();
  Mat6 C = Ainv * B * Ainv;
  for (int k = 0; k < 6; ++k)
    if (inv(k) == 0) C += weak_variance * V.col(k) * V.col(k).transpose();
  out.cov = 0.5 * (C + C.transpose());
  out.ok = out.cov.allFinite();
  return out;
}

Eigen::Matrix<double, 6, 6> conjugateCovariance(const Eigen::Matrix<double, 6, 6>& cov, const Eigen::Isometry3d& A) {
  const Eigen::Matrix3d R = A.linear();
  const Eigen::Vector3d t = A.translation();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  Eigen::Matrix<double, 6, 6> Ad = Eigen::Matrix<double, 6, 6>::Zero();
  Ad.topLeftCorner<3, 3>() = R;
  Ad.topRightCorner<3, 3>() = tx * R;
  Ad.bottomRightCorner<3, 3>() = R;
  const Eigen::Matrix<double, 6, 6> C = Ad * cov * Ad.transpose();
  return 0.5 * (C + C.transpose());
}

Eigen::Matrix<double, 6, 1> motionError(const Eigen::Isometry3d& T_true, const Eigen::Isometry3d& T) {
  const Eigen::Isometry3d D = T_true * T.inverse();
  const Eigen::AngleAxisd aa(D.linear());
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = D.translation();
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

namespace {
// The views adjustPoses moves, numbered (-1: held; *nv gets their count). The gauge: a group of
// views linked among themselves but to no held view could move as one body without changing any
// residual, so the first view of each such group is held too.
std::vector<int> poseVariables(int n, const std::vector<char>& fixed, const std::vector<PoseLink>& links, int* nv) {
  std::vector<int> root(n);
  for (int i = 0; i < n; ++i) root[i] = i;
  auto find = [&](int i) {
    while (root[i] != i) i = root[i] = root[root[i]];
    return i;
  };
  for (const PoseLink& l : links)
    if (!l.pairs.empty()) root[find(l.a)] = find(l.b);
  std::vector<char> held(n, 0), group_held(n, 0);
  for (int i = 0; i < n; ++i)
    if (i < static_cast<int>(fixed.size()) && fixed[i]) held[i] = group_held[find(i)] = 1;
  for (int i = 0; i < n; ++i)
    if (!group_held[find(i)]) held[i] = group_held[find(i)] = 1;
  std::vector<int> var(n, -1);
  *nv = 0;
  for (int i = 0; i < n; ++i)
    if (!held[i]) var[i] = (*nv)++;
  return var;
}

// d(T exp(omega, v) p) / d(omega, v) = R [-[p]x, I].
Eigen::Matrix<double, 3, 6> poseJacobian(const Eigen::Matrix3d& R, const Eigen::Vector3d& p) {
  Eigen::Matrix<double, 3, 6> J;
  Eigen::Matrix3d px;
  px << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0;
  J.leftCols<3>() = -R * px;
  J.rightCols<3>() = R;
  return J;
}

// The residual of every pair and, with H and g, its weighted Jacobians summed into the normal
// equations; returns the RMS Mahalanobis residual.
double poseSweep(const std::vector<Eigen::Isometry3d>& T, const std::vector<int>& var, const std::vector<PoseLink>& links,
                 double huber_sigma, Eigen::MatrixXd* H, Eigen::VectorXd* g) {
  double s = 0;
  size_t count = 0;
  for (const PoseLink& l : links) {
    const Eigen::Matrix3d Ra = T[l.a].linear(), Rb = T[l.b].linear();
    const int va = var[l.a], vb = var[l.b];
    for (const auto& [ia, ib] : l.pairs) {
      const Eigen::Vector3d& pa = (*l.points_a)[ia];
      const Eigen::Vector3d& pb = (*l.points_b)[ib];
      const Eigen::Vector3d r = T[l.a] * pa - T[l.b] * pb;
      const Eigen::Matrix3d W = (Ra * (*l.cov_a)[ia] * Ra.transpose() + Rb * (*l.cov_b)[ib] * Rb.transpose()).inverse();
      const double m2 = std::max(r.dot(W * r), 0.0);
      s += m2;
      ++count;
      if (!H) continue;
      const double m = std::sqrt(m2);
      const double w = m <= huber_sigma ? 1.0 : huber_sigma / m;
      Eigen::Matrix<double, 3, 6> Ja, Jb;
      if (va >= 0) Ja = poseJacobian(Ra, pa);
      if (vb >= 0) Jb = -poseJacobian(Rb, pb);
      const Eigen::Matrix3d Ww = w * W;
      if (va >= 0) {
        H->block<6, 6>(6 * va, 6 * va) += Ja.transpose() * Ww * Ja;
        g->segment<6>(6 * va) += Ja.transpose() * Ww * r;
      }
      if (vb >= 0) {
        H->block<6, 6>(6 * vb, 6 * vb) += Jb.transpose() * Ww * Jb;
        g->segment<6>(6 * vb) += Jb.transpose() * Ww * r;
      }
      if (va >= 0 && vb >= 0) {
        const Eigen::Matrix<double, 6, 6> C = Ja.transpose() * Ww * Jb;
        H->block<6, 6>(6 * va, 6 * vb) += C;
        H->block<6, 6>(6 * vb, 6 * va) += C.transpose();
      }
    }
  }
  return count ? std::sqrt(s / static_cast<double>(count)) : 0.0;
}
}  // namespace

double adjustPoses(std::vector<Eigen::Isometry3d>* T_world, const std::vector<char>& fixed,
                   const std::vector<PoseLink>& links, const PoseAdjustOptions& opt) {
  std::vector<Eigen::Isometry3d>& T = *T_world;
  const int n = static_cast<int>(T.size());
  int nv = 0;
  const std::vector<int> var = poseVariables(n, fixed, links, &nv);
  auto sweep = [&](Eigen::MatrixXd* H, Eigen::VectorXd* g) { return poseSweep(T, var, links, opt.huber_sigma, H, g); };
  if (nv == 0) return sweep(nullptr, nullptr);
  for (int it = 0; it < opt.iterations; ++it) {
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6 * nv, 6 * nv);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(6 * nv);
    sweep(&H, &g);
    // A little damping keeps a view without links (a zero block) where it is.
    H.diagonal().array() += 1e-6 * (1.0 + H.diagonal().array());
    const Eigen::VectorXd delta = -H.ldlt().solve(g);
    if (!delta.allFinite()) break;
    double largest = 0;
    for (int i = 0; i < n; ++i) {
      if (var[i] < 0) continue;
      const Eigen::Vector3d om = delta.segment<3>(6 * var[i]), v = delta.segment<3>(6 * var[i] + 3);
      T[i] = T[i] * stepMotion(om, v);
      largest = std::max({largest, om.norm(), v.norm()});
    }
    if (largest < 1e-9) break;
  }
  return sweep(nullptr, nullptr);
}

Eigen::Isometry3d scaleMotion(const Eigen::Isometry3d& T, double s) {
  const Eigen::AngleAxisd aa(T.linear());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::AngleAxisd(aa.angle() * s, aa.axis()).toRotationMatrix();
  out.translation() = T.translation() * s;
  return out;
}

}  // namespace rgbdvo
