#include "core/kabsch.hpp"

#include <Eigen/SVD>
#include <cmath>

namespace rgbdvo {

bool kabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
            const std::vector<int>& idx, Eigen::Isometry3d* T) {
  const size_t n = idx.empty() ? src.size() : idx.size();
  if (n < 3 || src.size() != dst.size()) return false;
  auto at = [&](size_t k) { return idx.empty() ? k : static_cast<size_t>(idx[k]); };
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cd = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < n; ++k) {
    cs += src[at(k)];
    cd += dst[at(k)];
  }
  cs /= static_cast<double>(n);
  cd /= static_cast<double>(n);
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < n; ++k) H += (src[at(k)] - cs) * (dst[at(k)] - cd).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  // Collinear or coincident points leave the rotation about their line undetermined.
  if (!(sv(0) > 1e-12) || sv(1) < 1e-9 * sv(0)) return false;
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((V * U.transpose()).determinant() < 0) D(2, 2) = -1.0;  // reflection -> proper rotation
  const Eigen::Matrix3d R = V * D * U.transpose();
  T->setIdentity();
  T->linear() = R;
  T->translation() = cd - R * cs;
  return true;
}

double residualRms(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                   const std::vector<int>& idx, const Eigen::Isometry3d& T) {
  if (idx.empty()) return 0.0;
  double s = 0;
  for (int i : idx) s += (T * src[i] - dst[i]).squaredNorm();
  return std::sqrt(s / static_cast<double>(idx.size()));
}

RansacResult ransacKabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                          const std::vector<int>& idx, const RansacOptions& opt, std::mt19937_64& rng) {
  RansacResult res;
  const int n = static_cast<int>(idx.size());
  res.threshold_m = opt.threshold_m;
  if (n < 3) return res;
  std::uniform_int_distribution<int> pick(0, n - 1);
  // Inlier ratio read as inliers / pairs tested (the paper's "too few inliers").
  const int need = static_cast<int>(std::ceil(opt.min_ratio * n - 1e-9));
  double th = opt.threshold_m;
  std::vector<int> inl;
  inl.reserve(n);
  for (int raise = 0; raise <= opt.max_raises; ++raise) {
    const double th2 = th * th;
    for (int draw = 0; draw < opt.draws; ++draw) {
      ++res.draws_total;
      int a = pick(rng), b = pick(rng), c = pick(rng);
      while (b == a) b = pick(rng);
      while (c == a || c == b) c = pick(rng);
      const std::vector<int> three{idx[a], idx[b], idx[c]};
      Eigen::Isometry3d T;
      if (!kabsch(src, dst, three, &T)) continue;
      inl.clear();
      const Eigen::Matrix3d R = T.linear();
      const Eigen::Vector3d t = T.translation();
      for (int k = 0; k < n; ++k) {
        const int i = idx[k];
        if ((R * src[i] + t - dst[i]).squaredNorm() < th2) inl.push_back(i);
        else if (static_cast<int>(inl.size()) + (n - 1 - k) < need) break;  // cannot reach the ratio
      }
      if (static_cast<int>(inl.size()) >= need) {
        res.ok = true;
        res.T = T;
        res.inliers = inl;
        res.threshold_m = th;
        res.raises = raise;
        return res;
      }
    }
    th *= opt.growth;
  }
  res.threshold_m = th / opt.growth;
  res.raises = opt.max_raises;
  return res;
}

}  // namespace rgbdvo
