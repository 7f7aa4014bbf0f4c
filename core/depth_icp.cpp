#include "core/depth_icp.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace rgbdvo {

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// The rigid motion of a step [v; omega]: translation v, rotation exp(omega), applied on the left.
Eigen::Isometry3d stepMotion(const Vec6& x) {
  Eigen::Isometry3d s = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d omega = x.tail<3>();
  const double angle = omega.norm();
  if (angle > 1e-15) s.linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
  s.translation() = x.head<3>();
  return s;
}

DepthPyramid::Level makeLevel(const cv::Mat& depth, const CameraIntrinsics& cam, int step, const DepthIcpOptions& opt) {
  DepthPyramid::Level L;
  L.step = step;
  const int w = depth.cols / step, h = depth.rows / step;
  // Pixel (u, v) of the level is the step x step block at full-resolution (u step, v step); its
  // centre is at full-resolution (u step + (step - 1) / 2, same for v).
  const double off = 0.5 * (step - 1);
  L.fx = cam.fx / step;
  L.fy = cam.fy / step;
  L.cx = (cam.cx - off) / step;
  L.cy = (cam.cy - off) / step;
  L.vertices = cv::Mat(h, w, CV_32FC3, cv::Scalar::all(0));
  L.normals = cv::Mat(h, w, CV_32FC3, cv::Scalar::all(0));
  const double inv_scale = 1.0 / cam.depth_scale;
  // A block's depth is the mean of its valid pixels (the sensor noise averages down), when at
  // least half are valid and they span no discontinuity.
  const uint16_t lo = static_cast<uint16_t>(std::min(65535.0, std::ceil(opt.min_depth_m * cam.depth_scale)));
  const uint16_t hi = static_cast<uint16_t>(std::min(65535.0, std::floor(opt.max_depth_m * cam.depth_scale)));
  const double max_span = opt.max_normal_depth_step_m * cam.depth_scale;
  const int need = (step * step + 1) / 2;
  for (int v = 0; v < h; ++v) {
    cv::Vec3f* vrow = L.vertices.ptr<cv::Vec3f>(v);
    for (int u = 0; u < w; ++u) {
      double sum = 0;
      int n = 0;
      uint16_t mn = 65535, mx = 0;
      for (int dv = 0; dv < step; ++dv) {
        const uint16_t* drow = depth.ptr<uint16_t>(v * step + dv) + u * step;
        for (int du = 0; du < step; ++du) {
          const uint16_t d = drow[du];
          if (d < lo || d > hi || d == 0) continue;
          sum += d;
          ++n;
          mn = std::min(mn, d);
          mx = std::max(mx, d);
        }
      }
      if (n < need || mx - mn > max_span) continue;
      const double z = sum / n * inv_scale;
      vrow[u] = cv::Vec3f(static_cast<float>((u - L.cx) * z / L.fx), static_cast<float>((v - L.cy) * z / L.fy),
                          static_cast<float>(z));
    }
  }
  const float max_step = static_cast<float>(opt.max_normal_depth_step_m * step);
  for (int v = 1; v + 1 < h; ++v) {
    for (int u = 1; u + 1 < w; ++u) {
      const cv::Vec3f& c = L.vertices.at<cv::Vec3f>(v, u);
      if (c[2] == 0) continue;
      const cv::Vec3f& l = L.vertices.at<cv::Vec3f>(v, u - 1);
      const cv::Vec3f& r = L.vertices.at<cv::Vec3f>(v, u + 1);
      const cv::Vec3f& t = L.vertices.at<cv::Vec3f>(v - 1, u);
      const cv::Vec3f& b = L.vertices.at<cv::Vec3f>(v + 1, u);
      if (l[2] == 0 || r[2] == 0 || t[2] == 0 || b[2] == 0) continue;
      if (std::fabs(l[2] - r[2]) > max_step || std::fabs(t[2] - b[2]) > max_step) continue;
      const Eigen::Vector3f dx(r[0] - l[0], r[1] - l[1], r[2] - l[2]);
      const Eigen::Vector3f dy(b[0] - t[0], b[1] - t[1], b[2] - t[2]);
      Eigen::Vector3f n = dx.cross(dy);
      const float norm = n.norm();
      if (!(norm > 0)) continue;
      n /= norm;
      if (n.dot(Eigen::Vector3f(c[0], c[1], c[2])) > 0) n = -n;  // facing the camera
      L.normals.at<cv::Vec3f>(v, u) = cv::Vec3f(n.x(), n.y(), n.z());
      ++L.valid;
    }
  }
  return L;
}

struct Normal {
  Mat6 H = Mat6::Zero();
  Vec6 g = Vec6::Zero();
  double sq = 0;
  int pairs = 0;
};

// One linearisation of the point-to-plane cost at T (maps `cur` points into `ref`).
Normal linearise(const DepthPyramid::Level& ref, const DepthPyramid::Level& cur, const Eigen::Isometry3d& T,
                 double max_dist, double min_cos, double huber) {
  Normal ne;
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  const int w = ref.vertices.cols, h = ref.vertices.rows;
  const double max_d2 = max_dist * max_dist;
  for (int v = 1; v + 1 < cur.vertices.rows; ++v) {
    const cv::Vec3f* vrow = cur.vertices.ptr<cv::Vec3f>(v);
    const cv::Vec3f* nrow = cur.normals.ptr<cv::Vec3f>(v);
    for (int u = 1; u + 1 < cur.vertices.cols; ++u) {
      const cv::Vec3f& nc = nrow[u];
      if (nc[2] == 0 && nc[0] == 0 && nc[1] == 0) continue;
      const cv::Vec3f& pc = vrow[u];
      const Eigen::Vector3d p = R * Eigen::Vector3d(pc[0], pc[1], pc[2]) + t;
      if (p.z() <= 0.05) continue;
      const int ur = static_cast<int>(std::lround(ref.fx * p.x() / p.z() + ref.cx));
      const int vr = static_cast<int>(std::lround(ref.fy * p.y() / p.z() + ref.cy));
      if (ur < 1 || vr < 1 || ur >= w - 1 || vr >= h - 1) continue;
      const cv::Vec3f& nr = ref.normals.at<cv::Vec3f>(vr, ur);
      if (nr[2] == 0 && nr[0] == 0 && nr[1] == 0) continue;
      const cv::Vec3f& pr = ref.vertices.at<cv::Vec3f>(vr, ur);
      const Eigen::Vector3d q(pr[0], pr[1], pr[2]);
      const Eigen::Vector3d d = p - q;
      if (d.squaredNorm() > max_d2) continue;
      const Eigen::Vector3d n(nr[0], nr[1], nr[2]);
      const Eigen::Vector3d ncr = R * Eigen::Vector3d(nc[0], nc[1], nc[2]);
      if (n.dot(ncr) < min_cos) continue;
      const double res = n.dot(d);
      // d res / d [v; omega] for T <- exp([v; omega]) T: [n^T, (p x n)^T].
      Vec6 J;
      J.head<3>() = n;
      J.tail<3>() = p.cross(n);
      const double a = std::fabs(res);
      const double wgt = a <= huber ? 1.0 : huber / a;
      ne.H.selfadjointView<Eigen::Upper>().rankUpdate(J, wgt);
      ne.g += wgt * res * J;
      ne.sq += res * res;
      ++ne.pairs;
    }
  }
  ne.H = ne.H.selfadjointView<Eigen::Upper>();
  return ne;
}

}  // namespace

DepthPyramid buildDepthPyramid(const cv::Mat& depth, const CameraIntrinsics& cam, const DepthIcpOptions& opt) {
  DepthPyramid P;
  if (depth.empty() || depth.type() != CV_16UC1) return P;
  for (int l = 0; l < opt.levels; ++l) P.levels.push_back(makeLevel(depth, cam, 1 << (opt.first_level + l), opt));
  return P;
}

DepthIcpResult depthIcp(const DepthPyramid& ref, const DepthPyramid& cur, const Eigen::Isometry3d& T0,
                        const DepthIcpOptions& opt) {
  DepthIcpResult out;
  out.T_ref_cur = T0;
  if (ref.empty() || cur.empty() || ref.levels.size() != cur.levels.size()) {
    out.why = "depth ICP: no depth to align";
    return out;
  }
  const double min_cos = std::cos(opt.max_normal_angle_deg * M_PI / 180.0);
  Eigen::Isometry3d T = T0;
  Normal last;
  Mat6 basis = Mat6::Identity();
  Vec6 strong = Vec6::Ones();
  for (int l = static_cast<int>(ref.levels.size()) - 1; l >= 0; --l) {
    const double max_dist = std::max(0.02, opt.max_distance_m / static_cast<double>(1 << (ref.levels.size() - 1 - l)));
    const int iters = l < static_cast<int>(opt.iterations.size()) ? opt.iterations[l] : 5;
    for (int it = 0; it < iters; ++it) {
      last = linearise(ref.levels[l], cur.levels[l], T, max_dist, min_cos, opt.huber_m);
      if (last.pairs < 6) break;
      // Solve in the eigenbasis; weak directions keep the prior's value.
      Eigen::SelfAdjointEigenSolver<Mat6> es(last.H);
      const Vec6 lambda = es.eigenvalues();
      basis = es.eigenvectors();
      const double top = lambda.maxCoeff();
      Vec6 y = Vec6::Zero();
      const Vec6 b = basis.transpose() * (-last.g);
      for (int i = 0; i < 6; ++i) {
        strong[i] = lambda[i] > opt.weak_ratio * top ? 1.0 : 0.0;
        if (strong[i] > 0) y[i] = b[i] / lambda[i];
      }
      const Vec6 x = basis * y;
      T = stepMotion(x) * T;
      if (x.head<3>().norm() < 1e-5 && x.tail<3>().norm() < 1e-5) break;
    }
  }
  // The pairs and the normal matrix at the estimate, finest level.
  last = linearise(ref.levels[0], cur.levels[0], T, std::max(0.02, opt.max_distance_m / (1 << (ref.levels.size() - 1))),
                   min_cos, opt.huber_m);
  out.T_ref_cur = T;
  out.pairs = last.pairs;
  out.valid_fraction = cur.levels[0].valid > 0 ? static_cast<double>(last.pairs) / cur.levels[0].valid : 0.0;
  out.rms_m = last.pairs > 0 ? std::sqrt(last.sq / last.pairs) : 0.0;
  out.information = last.H;
  if (last.pairs >= 6) {
    Eigen::SelfAdjointEigenSolver<Mat6> es(last.H);
    const double top = es.eigenvalues().maxCoeff();
    for (int i = 0; i < 6; ++i) {
      if (es.eigenvalues()[i] > opt.weak_ratio * top) continue;
      ++out.weak_directions;
      const Vec6 e = es.eigenvectors().col(i);
      for (int a = 0; a < 6; ++a)
        if (e[a] * e[a] > 0.5) out.weak_axes |= 1u << a;
    }
  }
  if (out.pairs < opt.min_pairs || out.valid_fraction < opt.min_valid_fraction) {
    out.why = "depth ICP: " + std::to_string(out.pairs) + " pairs (" + std::to_string(static_cast<int>(100 * out.valid_fraction)) +
              " % of the frame's depth), need " + std::to_string(opt.min_pairs) + " and " +
              std::to_string(static_cast<int>(100 * opt.min_valid_fraction)) + " %";
    return out;
  }
  out.ok = true;
  return out;
}

std::string weakAxesString(unsigned weak_axes) {
  static const char* names[6] = {"tx", "ty", "tz", "rx", "ry", "rz"};
  std::string s;
  for (int a = 0; a < 6; ++a)
    if (weak_axes & (1u << a)) s += (s.empty() ? "" : " ") + std::string(names[a]);
  return s;
}

}  // namespace rgbdvo
