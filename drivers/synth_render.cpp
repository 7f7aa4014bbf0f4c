#include "drivers/synth_render.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>

namespace rgbdvo::synth {

uint64_t mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

namespace {

// Standard normal by table lookup: 4096 quantiles Phi^-1((i + 0.5) / 4096), rescaled to unit
// variance (tails end at about +-3.5 sigma). A 12-bit slice of a hash selects one.
struct NormalTable {
  float q[4096];
  NormalTable() {
    double var = 0;
    for (int i = 0; i < 4096; ++i) {
      const double p = (i + 0.5) / 4096.0;
      double lo = -10, hi = 10;  // bisection on the CDF 0.5 * erfc(-x / sqrt 2)
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
      }
      q[i] = static_cast<float>(0.5 * (lo + hi));
      var += q[i] * static_cast<double>(q[i]) / 4096.0;
    }
    for (float& v : q) v = static_cast<float>(v / std::sqrt(var));
  }
};
const NormalTable& normalTable() {
  static const NormalTable t;
  return t;
}
inline float gauss12(const NormalTable& t, uint64_t bits) { return t.q[bits & 0xFFF]; }

inline uint64_t frameKey(uint64_t seed, uint64_t frame, uint64_t stream) {
  return mix64(mix64(seed ^ (stream * 0xD1B54A32D192ED03ull)) + frame);
}

}  // namespace

void parallelRows(int rows, int threads, const std::function<void(int, int)>& fn) {
  threads = std::max(1, std::min(threads, rows));
  if (threads == 1) {
    fn(0, rows);
    return;
  }
  // Blocks of 8 rows handed out in order to whichever thread is free: the cost per row varies
  // (silhouettes get supersampled), contiguous halves would leave one thread idle.
  constexpr int kBlock = 8;
  std::atomic<int> next{0};
  auto work = [&] {
    for (int b; (b = next.fetch_add(kBlock)) < rows;) fn(b, std::min(rows, b + kBlock));
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
}

// ------------------------------------------------------------------------------------------
RayTable::RayTable(const CameraIntrinsics& cam) : cam_(cam) {
  if (std::string err = cam.validate(); !err.empty()) throw std::invalid_argument("synthetic camera: " + err);
  table_.create(cam.height, cam.width, CV_32FC2);
  if (!cam.hasDistortion()) {
    for (int v = 0; v < cam.height; ++v) {
      cv::Vec2f* row = table_.ptr<cv::Vec2f>(v);
      for (int u = 0; u < cam.width; ++u) row[u] = cv::Vec2f(static_cast<float>((u - cam.cx) / cam.fx), static_cast<float>((v - cam.cy) / cam.fy));
    }
    return;
  }
  // Invert the radial-tangential model per pixel centre by fixed-point iteration (as OpenCV's
  // undistortPoints does; drivers do not link calib3d).
  const auto& k = cam.distortion;
  for (int v = 0; v < cam.height; ++v) {
    cv::Vec2f* row = table_.ptr<cv::Vec2f>(v);
    for (int u = 0; u < cam.width; ++u) {
      const double xd = (u - cam.cx) / cam.fx, yd = (v - cam.cy) / cam.fy;
      double x = xd, y = yd;
      for (int it = 0; it < 20; ++it) {
        const double r2 = x * x + y * y;
        const double radial = 1 + k[0] * r2 + k[1] * r2 * r2 + k[4] * r2 * r2 * r2;
        const double dx = 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x), dy = k[2] * (r2 + 2 * y * y) + 2 * k[3] * x * y;
        x = (xd - dx) / radial;
        y = (yd - dy) / radial;
      }
      row[u] = cv::Vec2f(static_cast<float>(x), static_cast<float>(y));
    }
  }
}

Eigen::Vector3d RayTable::ray(double u, double v) const {
  if (!cam_.hasDistortion()) return {(u - cam_.cx) / cam_.fx, (v - cam_.cy) / cam_.fy, 1.0};
  u = std::min(std::max(u, 0.0), cam_.width - 1.0);
  v = std::min(std::max(v, 0.0), cam_.height - 1.0);
  const int u0 = std::min(static_cast<int>(u), cam_.width - 2), v0 = std::min(static_cast<int>(v), cam_.height - 2);
  const double fu = u - u0, fv = v - v0;
  const cv::Vec2f a = table_.at<cv::Vec2f>(v0, u0), b = table_.at<cv::Vec2f>(v0, u0 + 1), c = table_.at<cv::Vec2f>(v0 + 1, u0), d = table_.at<cv::Vec2f>(v0 + 1, u0 + 1);
  const double x = (1 - fv) * ((1 - fu) * a[0] + fu * b[0]) + fv * ((1 - fu) * c[0] + fu * d[0]);
  const double y = (1 - fv) * ((1 - fu) * a[1] + fu * b[1]) + fv * ((1 - fu) * c[1] + fu * d[1]);
  return {x, y, 1.0};
}

// ------------------------------------------------------------------------------------------
namespace {

struct RayResult {
  Hit hit;
  float colour[3] = {0, 0, 0};
  float cos_inc = 0;
};

inline void castRay(const Scene& scene, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double px_angle, const std::vector<int>& boxes, RayResult& r) {
  const Eigen::Vector3d inv(1.0 / d.x(), 1.0 / d.y(), 1.0 / d.z());
  r.hit = scene.intersect(o, d, inv, boxes.data(), static_cast<int>(boxes.size()));
  if (r.hit.surface < 0) {
    r.colour[0] = r.colour[1] = r.colour[2] = 0;
    r.cos_inc = 0;
    return;
  }
  const Surface& s = scene.surface(r.hit.surface);
  const Eigen::Vector3d p = o + r.hit.t * d;
  const double len = d.norm();
  const double c = std::abs(d[s.axis]) / len;
  r.cos_inc = static_cast<float>(c);
  // Footprint: geometric mean of the pixel's extents across and along the slant.
  const double footprint = r.hit.t * len * px_angle / std::sqrt(std::max(c, 0.02));
  const Eigen::Vector3f c3 = scene.sampleRadiance(r.hit.surface, p[s.axis_s] - s.corner[s.axis_s], p[s.axis_r] - s.corner[s.axis_r], footprint);
  r.colour[0] = c3[0];
  r.colour[1] = c3[1];
  r.colour[2] = c3[2];
}

constexpr int kTile = 16;

// Per 16x16 tile, the boxes whose image-space bounding rectangle (grown by 2 px) meets the tile.
// Boxes entirely behind the camera are never listed; boxes crossing the z = 0.05 m plane, or any
// box when the camera has distortion, are listed everywhere (conservative).
std::vector<std::vector<int>> cullBoxes(const Scene& scene, const CameraIntrinsics& cam, const Eigen::Isometry3d& T_world_cam) {
  const int tw = (cam.width + kTile - 1) / kTile, th = (cam.height + kTile - 1) / kTile;
  std::vector<std::vector<int>> tiles(static_cast<size_t>(tw) * th);
  const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
  for (int b = 0; b < scene.boxCount(); ++b) {
    const Aabb& bx = scene.box(b);
    double umin = 1e30, umax = -1e30, vmin = 1e30, vmax = -1e30;
    int behind = 0, near = 0;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d p(c & 1 ? bx.hi.x() : bx.lo.x(), c & 2 ? bx.hi.y() : bx.lo.y(), c & 4 ? bx.hi.z() : bx.lo.z());
      const Eigen::Vector3d q = T_cam_world * p;
      if (q.z() <= 0) ++behind;
      if (q.z() <= 0.05) {
        ++near;
        continue;
      }
      const Eigen::Vector2d uv = cam.project(q);
      umin = std::min(umin, uv.x()), umax = std::max(umax, uv.x()), vmin = std::min(vmin, uv.y()), vmax = std::max(vmax, uv.y());
    }
    if (behind == 8) continue;
    int tx0 = 0, tx1 = tw - 1, ty0 = 0, ty1 = th - 1;
    if (near == 0 && !cam.hasDistortion()) {
      tx0 = static_cast<int>(std::floor((umin - 2) / kTile)), tx1 = static_cast<int>(std::floor((umax + 2) / kTile));
      ty0 = static_cast<int>(std::floor((vmin - 2) / kTile)), ty1 = static_cast<int>(std::floor((vmax + 2) / kTile));
      tx0 = std::max(tx0, 0), ty0 = std::max(ty0, 0), tx1 = std::min(tx1, tw - 1), ty1 = std::min(ty1, th - 1);
    }
    for (int ty = ty0; ty <= ty1; ++ty)
      for (int tx = tx0; tx <= tx1; ++tx) tiles[static_cast<size_t>(ty) * tw + tx].push_back(b);
  }
  return tiles;
}

}  // namespace

void renderView(const Scene& scene, const RayTable& rays, const Eigen::Isometry3d& T_world_cam, const RenderOptions& opt, RenderedView& out) {
  const CameraIntrinsics& cam = rays.camera();
  const int W = cam.width, H = cam.height;
  const Eigen::Vector3d o = T_world_cam.translation();
  if (!scene.isFree(o, 0.0))
    throw std::invalid_argument("synthetic camera at (" + std::to_string(o.x()) + ", " + std::to_string(o.y()) + ", " + std::to_string(o.z()) + "): expected inside the room and outside every box");
  const Eigen::Matrix3d R = T_world_cam.linear();
  out.radiance.create(H, W, CV_32FC3);
  out.depth_m.create(H, W, CV_32FC1);
  out.surface.create(H, W, CV_16UC1);
  out.cos_inc.create(H, W, CV_32FC1);
  const double px_angle = 1.0 / std::sqrt(std::abs(cam.fx * cam.fy));
  const std::vector<std::vector<int>> tiles = cullBoxes(scene, cam, T_world_cam);
  const int tw = (W + kTile - 1) / kTile;

  parallelRows(H, opt.threads, [&](int v0, int v1) {
    RayResult r;
    for (int v = v0; v < v1; ++v) {
      const cv::Vec2f* tr = rays.table().ptr<cv::Vec2f>(v);
      float* rad = out.radiance.ptr<float>(v);
      float* dep = out.depth_m.ptr<float>(v);
      uint16_t* sid = out.surface.ptr<uint16_t>(v);
      float* ci = out.cos_inc.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        const Eigen::Vector3d d = R * Eigen::Vector3d(tr[u][0], tr[u][1], 1.0);
        castRay(scene, o, d, px_angle, tiles[static_cast<size_t>(v / kTile) * tw + u / kTile], r);
        rad[3 * u] = r.colour[0];
        rad[3 * u + 1] = r.colour[1];
        rad[3 * u + 2] = r.colour[2];
        // The table's rays have z = 1 in the camera frame, so t is the depth along +Z.
        dep[u] = r.hit.surface >= 0 ? static_cast<float>(r.hit.t) : 0.0f;
        sid[u] = static_cast<uint16_t>(r.hit.surface + 1);
        ci[u] = r.cos_inc;
      }
    }
  });

  const int n = opt.aa_grid;
  if (n <= 1) return;
  // Silhouette and crease pixels (a 4-neighbour on another surface) get n x n samples; inside a
  // surface the mip filtering already band-limits the texture.
  parallelRows(H, opt.threads, [&](int v0, int v1) {
    RayResult r;
    for (int v = v0; v < v1; ++v) {
      const uint16_t* sid = out.surface.ptr<uint16_t>(v);
      const uint16_t* up = out.surface.ptr<uint16_t>(std::max(v - 1, 0));
      const uint16_t* dn = out.surface.ptr<uint16_t>(std::min(v + 1, H - 1));
      float* rad = out.radiance.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        const uint16_t s = sid[u];
        const bool edge = up[u] != s || dn[u] != s || sid[std::max(u - 1, 0)] != s || sid[std::min(u + 1, W - 1)] != s;
        if (!edge) continue;
        float acc[3] = {0, 0, 0};
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < n; ++i) {
            const double du = (i + 0.5) / n - 0.5, dv = (j + 0.5) / n - 0.5;
            const Eigen::Vector3d d = R * rays.ray(u + du, v + dv);
            castRay(scene, o, d, px_angle / n, tiles[static_cast<size_t>(v / kTile) * tw + u / kTile], r);
            acc[0] += r.colour[0], acc[1] += r.colour[1], acc[2] += r.colour[2];
          }
        const float k = 1.0f / (n * n);
        rad[3 * u] = acc[0] * k, rad[3 * u + 1] = acc[1] * k, rad[3 * u + 2] = acc[2] * k;
      }
    }
  });
}

// ------------------------------------------------------------------------------------------
double DepthModel::disparityNoisePx(double fx) const {
  const double bf = baseline_m * fx;
  const double total = sigma_coeff * bf, quant2 = disparity_step_px * disparity_step_px / 12.0;
  return std::sqrt(std::max(0.0, total * total - quant2));
}

double DepthModel::sigma(double z, double fx, double depth_scale) const {
  const double bf = baseline_m * fx;
  const double sd = disparityNoisePx(fx);
  const double sd_total2 = sd * sd + disparity_step_px * disparity_step_px / 12.0;
  return std::sqrt(z * z * z * z / (bf * bf) * sd_total2 + 1.0 / (12.0 * depth_scale * depth_scale));
}

cv::Mat simulateDepth(const RenderedView& view, const CameraIntrinsics& cam, const DepthModel& m, uint64_t seed, uint64_t frame, int threads) {
  const int W = view.depth_m.cols, H = view.depth_m.rows;
  cv::Mat out(H, W, CV_16UC1, cv::Scalar(0));
  const double scale = cam.depth_scale;
  if (!m.enabled) {
    for (int v = 0; v < H; ++v) {
      const float* z = view.depth_m.ptr<float>(v);
      uint16_t* o = out.ptr<uint16_t>(v);
      for (int u = 0; u < W; ++u)
        if (z[u] >= m.min_m && z[u] <= m.max_m) o[u] = static_cast<uint16_t>(std::min(65535.0, std::round(z[u] * scale)));
    }
    return out;
  }
  const double bf = m.baseline_m * cam.fx;
  const float sd = static_cast<float>(m.disparityNoisePx(cam.fx));
  const double step = m.disparity_step_px;
  auto jump = [&](float z) { return static_cast<float>(m.edge_jump_m + 0.02 * z); };

  // Edge marks: 2 on a pixel with a 4-neighbour across a depth jump, 1 on its 8-neighbours;
  // 3 in a projector shadow.
  cv::Mat mark(H, W, CV_8UC1, cv::Scalar(0));
  parallelRows(H, threads, [&](int v0, int v1) {
    for (int v = v0; v < v1; ++v) {
      const float* z = view.depth_m.ptr<float>(v);
      const float* zu = view.depth_m.ptr<float>(std::max(v - 1, 0));
      const float* zd = view.depth_m.ptr<float>(std::min(v + 1, H - 1));
      uint8_t* mk = mark.ptr<uint8_t>(v);
      for (int u = 0; u < W; ++u) {
        const float c = z[u], j = jump(c);
        const float n4[4] = {zu[u], zd[u], z[std::max(u - 1, 0)], z[std::min(u + 1, W - 1)]};
        for (float q : n4)
          if (std::abs(q - c) > j) mk[u] = 2;
      }
    }
  });
  cv::Mat dil;
  cv::dilate(mark, dil, cv::Mat::ones(3, 3, CV_8UC1));
  for (int v = 0; v < H; ++v) {
    uint8_t* mk = mark.ptr<uint8_t>(v);
    const uint8_t* dl = dil.ptr<uint8_t>(v);
    for (int u = 0; u < W; ++u)
      if (mk[u] == 0 && dl[u]) mk[u] = 1;
  }
  if (m.projector_shadow) {
    // The projector sits at +X: background just left of a foreground object's left edge does
    // not see the pattern, over the disparity difference baseline * fx * (1/z_fg - 1/z_bg).
    for (int v = 0; v < H; ++v) {
      const float* z = view.depth_m.ptr<float>(v);
      uint8_t* mk = mark.ptr<uint8_t>(v);
      for (int u = 1; u < W; ++u) {
        const float zf = z[u], zb = z[u - 1];
        if (!(zf > 0 && zb > zf + jump(zf))) continue;
        const int w = static_cast<int>(std::ceil(bf * (1.0 / zf - 1.0 / zb)));
        for (int k = u - 1; k >= 0 && k >= u - w; --k)
          if (z[k] > zf + jump(zf)) mk[k] = 3;
      }
    }
  }

  const uint64_t key = frameKey(seed, frame, 1);
  const NormalTable& nt = normalTable();
  // The correlated part of the noise: per-pixel normal draws blurred by a Gaussian and rescaled
  // to unit variance (the blur divides it by the kernel's L2 norm squared).
  const float a_corr = static_cast<float>(std::sqrt(std::min(1.0, std::max(0.0, m.corr_fraction))));
  const float a_white = std::sqrt(1.0f - a_corr * a_corr);
  // Scratch of the calling thread (named through a reference: inside the worker lambdas a
  // thread_local name would denote the worker's own instance).
  thread_local cv::Mat field_scratch;
  cv::Mat& field = field_scratch;
  field.create(H, W, CV_32FC1);
  if (a_corr > 0 && m.corr_sigma_px > 0) {
    const uint64_t key_field = frameKey(seed, frame, 3);
    parallelRows(H, threads, [&](int v0, int v1) {
      for (int v = v0; v < v1; ++v) {
        float* f = field.ptr<float>(v);
        for (int u = 0; u < W; ++u) f[u] = gauss12(nt, mix64(key_field + static_cast<uint64_t>(v) * W + u));
      }
    });
    const int ksize = 2 * static_cast<int>(std::ceil(3 * m.corr_sigma_px)) + 1;
    const cv::Mat k = cv::getGaussianKernel(ksize, m.corr_sigma_px, CV_64F);
    const double norm = k.dot(k);  // 2-D kernel's sum of squares is this squared
    cv::GaussianBlur(field, field, cv::Size(ksize, ksize), m.corr_sigma_px, m.corr_sigma_px, cv::BORDER_REFLECT);
    field *= 1.0 / norm;
  } else {
    field.setTo(0);
  }
  parallelRows(H, threads, [&](int v0, int v1) {
    for (int v = v0; v < v1; ++v) {
      const float* z = view.depth_m.ptr<float>(v);
      const float* ci = view.cos_inc.ptr<float>(v);
      const uint8_t* mk = mark.ptr<uint8_t>(v);
      const float* fc = field.ptr<float>(v);
      uint16_t* o = out.ptr<uint16_t>(v);
      for (int u = 0; u < W; ++u) {
        const double zt = z[u];
        if (!(zt >= m.min_m && zt <= m.max_m) || mk[u] == 3) continue;
        // One hash per pixel: 16 bits grazing draw, 12 edge, 12 speckle, 12 noise quantile.
        const uint64_t h1 = mix64(key + static_cast<uint64_t>(v) * W + u);
        const float p = static_cast<float>(h1 & 0xFFFF) * (1.0f / 65536.0f);
        const float c = ci[u];
        if (c < m.grazing_cos_drop) continue;
        if (c < m.grazing_cos_ramp && p < (m.grazing_cos_ramp - c) / (m.grazing_cos_ramp - m.grazing_cos_drop)) continue;
        const float p2 = static_cast<float>((h1 >> 16) & 0xFFF) * (1.0f / 4096.0f);
        if (mk[u] == 2 && p2 < m.edge_drop_prob) continue;
        if (mk[u] == 1 && p2 < 0.5 * m.edge_drop_prob) continue;
        if (static_cast<float>((h1 >> 28) & 0xFFF) * (1.0f / 4096.0f) < m.speckle_drop_prob) continue;
        const double d = bf / zt + sd * (a_corr * fc[u] + a_white * gauss12(nt, h1 >> 40));
        if (!(d > 0.5 * step) || !(d > 0)) continue;
        const double dq = step > 0 ? static_cast<double>(static_cast<int64_t>(d / step + 0.5)) * step : d;
        const double zn = bf / dq;
        o[u] = static_cast<uint16_t>(std::min(65535.0, zn * scale + 0.5));
      }
    }
  });
  return out;
}

cv::Mat simulateColour(const cv::Mat& radiance, double gain, const ColourModel& m, uint64_t seed, uint64_t frame, int threads) {
  const int W = radiance.cols, H = radiance.rows;
  cv::Mat out(H, W, CV_8UC3);
  const uint64_t key = frameKey(seed, frame, 2);
  const NormalTable& nt = normalTable();
  // Noise sigma by signal level (levels 0..1023; brighter values saturate anyway).
  float sigma[1024];
  for (int i = 0; i < 1024; ++i) sigma[i] = static_cast<float>(std::sqrt(m.read_sigma * m.read_sigma + m.shot_coeff * i));
  const double cx = (W - 1) / 2.0, cy = (H - 1) / 2.0, r2max = cx * cx + cy * cy;
  parallelRows(H, threads, [&](int v0, int v1) {
    for (int v = v0; v < v1; ++v) {
      const float* in = radiance.ptr<float>(v);
      uint8_t* o = out.ptr<uint8_t>(v);
      const double dy2 = (v - cy) * (v - cy);
      for (int u = 0; u < W; ++u) {
        const float g = static_cast<float>(255.0 * gain * (1.0 - m.vignetting * ((u - cx) * (u - cx) + dy2) / r2max));
        const uint64_t h = m.enabled ? mix64(key + static_cast<uint64_t>(v) * W + u) : 0;
        for (int c = 0; c < 3; ++c) {
          float x = std::max(0.0f, in[3 * u + c] * g);
          if (m.enabled) x += sigma[std::min(static_cast<int>(x), 1023)] * gauss12(nt, h >> (12 * c));
          o[3 * u + c] = static_cast<uint8_t>(std::min(255.0f, std::max(0.0f, x)) + 0.5f);
        }
      }
    }
  });
  return out;
}

cv::Mat rotationalBlur(const cv::Mat& radiance, const CameraIntrinsics& cam, const Eigen::Matrix3d& R_mid_start, const Eigen::Matrix3d& R_mid_end, int samples,
                       int threads) {
  if (samples < 2) return radiance.clone();
  Eigen::Matrix3d K;
  K << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1;
  const Eigen::Matrix3d Kinv = K.inverse();
  // Pixel x seen at the start of the exposure shows what the mid-exposure image has at
  // K R_mid_start K^-1 x (likewise at the end).
  const Eigen::Matrix3f Ha = (K * R_mid_start * Kinv).cast<float>(), Hb = (K * R_mid_end * Kinv).cast<float>();
  const int W = radiance.cols, H = radiance.rows;
  cv::Mat out(H, W, CV_32FC3);
  const float inv_n = 1.0f / samples;
  // The image motion varies slowly across the image: take it constant over 8 x 8 tiles (at the
  // tile centre), so each sample has the same bilinear weights for all pixels of the tile. The
  // error is below 0.1 px for a 1 deg roll during the exposure.
  constexpr int kT = 8;
  parallelRows((H + kT - 1) / kT, threads, [&](int ty0, int ty1) {
    std::vector<int> ox(samples), oy(samples);
    std::vector<float> w00(samples), w10(samples), w01(samples), w11(samples);
    for (int ty = ty0; ty < ty1; ++ty) {
      const int v0 = ty * kT, v1 = std::min(H, v0 + kT);
      for (int u0 = 0; u0 < W; u0 += kT) {
        const int u1 = std::min(W, u0 + kT);
        const Eigen::Vector3f c(0.5f * (u0 + u1 - 1), 0.5f * (v0 + v1 - 1), 1.0f);
        const Eigen::Vector3f a = Ha * c, b = Hb * c;
        const float dax = a.x() / a.z() - c.x(), day = a.y() / a.z() - c.y(), dbx = b.x() / b.z() - c.x(), dby = b.y() / b.z() - c.y();
        bool inside = true;
        for (int k = 0; k < samples; ++k) {
          const float f = static_cast<float>(k) / (samples - 1);
          const float dx = dax + f * (dbx - dax), dy = day + f * (dby - day);
          ox[k] = static_cast<int>(std::floor(dx)), oy[k] = static_cast<int>(std::floor(dy));
          const float fx = dx - ox[k], fy = dy - oy[k];
          w00[k] = (1 - fx) * (1 - fy), w10[k] = fx * (1 - fy), w01[k] = (1 - fx) * fy, w11[k] = fx * fy;
          inside = inside && u0 + ox[k] >= 0 && u1 + ox[k] < W && v0 + oy[k] >= 0 && v1 + oy[k] < H;
        }
        for (int v = v0; v < v1; ++v) {
          float* o = out.ptr<float>(v);
          for (int u = u0; u < u1; ++u) {
            float acc[3] = {0, 0, 0};
            for (int k = 0; k < samples; ++k) {
              int x = u + ox[k], y = v + oy[k];
              if (!inside) x = std::min(std::max(x, 0), W - 2), y = std::min(std::max(y, 0), H - 2);
              const float* r0 = radiance.ptr<float>(y) + 3 * x;
              const float* r1 = radiance.ptr<float>(y + 1) + 3 * x;
              for (int ch = 0; ch < 3; ++ch) acc[ch] += w00[k] * r0[ch] + w10[k] * r0[3 + ch] + w01[k] * r1[ch] + w11[k] * r1[3 + ch];
            }
            o[3 * u] = acc[0] * inv_n, o[3 * u + 1] = acc[1] * inv_n, o[3 * u + 2] = acc[2] * inv_n;
          }
        }
      }
    }
  });
  return out;
}

}  // namespace rgbdvo::synth
