#include "drivers/synth_scene.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace rgbdvo::synth {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string str(const Eigen::Vector3d& v) {
  std::ostringstream os;
  os << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return os.str();
}

// Bilinear texel fetch in 8.8 fixed point (integer weights summing to 65536): out[c] is
// 65536 * the interpolated 8-bit value. Coordinates are clamped to the texture (edge texels
// extend to the border).
inline void bilinear(const cv::Mat& m, float x, float y, int out[3]) {
  const int w = m.cols, h = m.rows;
  x = std::min(std::max(x, 0.0f), static_cast<float>(w - 1));
  y = std::min(std::max(y, 0.0f), static_cast<float>(h - 1));
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
  const int wx = static_cast<int>((x - x0) * 256.0f), wy = static_cast<int>((y - y0) * 256.0f);
  const uint8_t* r0 = m.ptr<uint8_t>(y0);
  const uint8_t* r1 = m.ptr<uint8_t>(y1);
  const int w00 = (256 - wx) * (256 - wy), w10 = wx * (256 - wy), w01 = (256 - wx) * wy, w11 = wx * wy;
  const uint8_t *a = r0 + 3 * x0, *b = r0 + 3 * x1, *c = r1 + 3 * x0, *d = r1 + 3 * x1;
  for (int k = 0; k < 3; ++k) out[k] = w00 * a[k] + w10 * b[k] + w01 * c[k] + w11 * d[k];
}

}  // namespace

Scene::Scene(const Aabb& room, const Lighting& lighting) : room_(room), lighting_(lighting) {
  for (int k = 0; k < 3; ++k)
    if (!(room.hi[k] > room.lo[k])) throw std::invalid_argument("synthetic room " + str(room.lo) + " - " + str(room.hi) + ": empty, expected lo < hi on every axis");
  addFaces(room_, true);
}

int Scene::addBox(const Aabb& b) {
  for (int k = 0; k < 3; ++k) {
    if (!(b.hi[k] > b.lo[k])) throw std::invalid_argument("synthetic box " + str(b.lo) + " - " + str(b.hi) + ": empty, expected lo < hi on every axis");
    if (b.lo[k] < room_.lo[k] || b.hi[k] > room_.hi[k])
      throw std::invalid_argument("synthetic box " + str(b.lo) + " - " + str(b.hi) + ": leaves the room " + str(room_.lo) + " - " + str(room_.hi));
  }
  boxes_.push_back(b);
  addFaces(b, false);
  return static_cast<int>(boxes_.size()) - 1;
}

void Scene::addFaces(const Aabb& b, bool inward) {
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      Surface s;
      s.axis = axis;
      s.plane = side ? b.hi[axis] : b.lo[axis];
      s.normal = Eigen::Vector3d::Zero();
      // Room faces look inward, box faces outward.
      s.normal[axis] = (side == 0) == inward ? 1.0 : -1.0;
      s.corner = b.lo;
      s.corner[axis] = s.plane;
      const int a1 = surfaceAxisS(axis), a2 = surfaceAxisR(axis);
      s.axis_s = a1;
      s.axis_r = a2;
      s.size_s = b.hi[a1] - b.lo[a1];
      s.size_r = b.hi[a2] - b.lo[a2];
      surfaces_.push_back(std::move(s));
      setTexture(static_cast<int>(surfaces_.size()) - 1, cv::Mat(1, 1, CV_8UC3, cv::Scalar(128, 128, 128)), false);
    }
  }
}

void Scene::setTexture(int id, const cv::Mat& bgr, bool textured) {
  if (id < 0 || id >= surfaceCount())
    throw std::invalid_argument("synthetic surface id " + std::to_string(id) + ": expected 0.." + std::to_string(surfaceCount() - 1));
  if (bgr.type() != CV_8UC3 || bgr.empty())
    throw std::invalid_argument("synthetic texture for surface " + std::to_string(id) + ": expected a non-empty CV_8UC3 image");
  Surface& s = surfaces_[id];
  s.textured = textured;
  s.blank.clear();
  s.mips.clear();
  s.per_m_s.clear();
  s.per_m_r.clear();
  // Bake the (smooth) lighting: evaluate it on a coarse grid of texel centres, interpolate.
  cv::Mat level0(bgr.size(), CV_8UC3);
  const int gw = std::max(2, std::min(bgr.cols, static_cast<int>(std::ceil(s.size_s / 0.05)) + 1));
  const int gh = std::max(2, std::min(bgr.rows, static_cast<int>(std::ceil(s.size_r / 0.05)) + 1));
  cv::Mat grid(gh, gw, CV_32FC1), irr;
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i) grid.at<float>(j, i) = static_cast<float>(shade(surfacePoint(id, s.size_s * i / (gw - 1), s.size_r * j / (gh - 1)), s.normal) / kRadianceScale);
  cv::resize(grid, irr, bgr.size(), 0, 0, cv::INTER_LINEAR);
  for (int y = 0; y < bgr.rows; ++y) {
    const uint8_t* in = bgr.ptr<uint8_t>(y);
    const float* e = irr.ptr<float>(y);
    uint8_t* out = level0.ptr<uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x)
      for (int c = 0; c < 3; ++c) out[3 * x + c] = cv::saturate_cast<uint8_t>(in[3 * x + c] * e[x]);
  }
  s.mips.push_back(level0);
  while (s.mips.back().cols > 1 || s.mips.back().rows > 1) {
    const cv::Mat& last = s.mips.back();
    cv::Mat next;
    if (last.cols < 2 || last.rows < 2) cv::resize(last, next, cv::Size((last.cols + 1) / 2, (last.rows + 1) / 2), 0, 0, cv::INTER_AREA);
    else cv::pyrDown(last, next);
    s.mips.push_back(next);
  }
  for (const cv::Mat& m : s.mips) {
    s.per_m_s.push_back(m.cols / s.size_s);
    s.per_m_r.push_back(m.rows / s.size_r);
  }
  s.texel_m = std::sqrt(1.0 / (s.per_m_s[0] * s.per_m_r[0]));
}

Hit Scene::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& inv) const {
  thread_local std::vector<int> all;
  if (static_cast<int>(all.size()) != boxCount()) {
    all.resize(boxes_.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  }
  return intersect(o, d, inv, all.data(), static_cast<int>(all.size()));
}

Hit Scene::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& inv, const int* list, int n) const {
  Hit h;
  double best = kInf;
  for (int k = 0; k < 3; ++k) {
    if (d[k] > 0) {
      const double t = (room_.hi[k] - o[k]) * inv[k];
      if (t < best) best = t, h.surface = 2 * k + 1;
    } else if (d[k] < 0) {
      const double t = (room_.lo[k] - o[k]) * inv[k];
      if (t < best) best = t, h.surface = 2 * k;
    }
  }
  for (int i = 0; i < n; ++i) {
    const int b = list[i];
    const Aabb& bx = boxes_[b];
    double tnear = -kInf, tfar = kInf;
    int axis = 0;
    for (int k = 0; k < 3; ++k) {
      double t1 = (bx.lo[k] - o[k]) * inv[k], t2 = (bx.hi[k] - o[k]) * inv[k];
      if (t1 > t2) std::swap(t1, t2);
      if (t1 > tnear) tnear = t1, axis = k;
      if (t2 < tfar) tfar = t2;
    }
    if (tnear <= tfar && tnear > 1e-9 && tnear < best) {
      best = tnear;
      h.surface = 6 * (b + 1) + 2 * axis + (d[axis] < 0 ? 1 : 0);
    }
  }
  h.t = best;
  if (!(best < kInf)) h.surface = -1;
  return h;
}

bool Scene::isBlank(int id, double u, double v) const {
  const Surface& s = surfaces_.at(id);
  if (!s.textured) return true;
  for (const cv::Rect2d& r : s.blank)
    if (u >= r.x && u < r.x + r.width && v >= r.y && v < r.y + r.height) return true;
  return false;
}

bool Scene::isFree(const Eigen::Vector3d& p, double m) const {
  for (int k = 0; k < 3; ++k)
    if (p[k] < room_.lo[k] + m || p[k] > room_.hi[k] - m) return false;
  for (const Aabb& b : boxes_) {
    bool inside = true;
    for (int k = 0; k < 3; ++k) inside = inside && p[k] > b.lo[k] - m && p[k] < b.hi[k] + m;
    if (inside) return false;
  }
  return true;
}

Eigen::Vector2d Scene::surfaceCoords(int id, const Eigen::Vector3d& p) const {
  const Surface& s = surfaces_.at(id);
  return {p[s.axis_s] - s.corner[s.axis_s], p[s.axis_r] - s.corner[s.axis_r]};
}

Eigen::Vector3d Scene::surfacePoint(int id, double u, double v) const {
  const Surface& s = surfaces_.at(id);
  Eigen::Vector3d p = s.corner;
  p[s.axis_s] += u;
  p[s.axis_r] += v;
  return p;
}

namespace {
// log2 to about 0.01 (enough to pick a mip level), without libm.
inline float fastLog2(float x) {
  uint32_t i;
  std::memcpy(&i, &x, 4);
  const float e = static_cast<float>(static_cast<int>((i >> 23) & 255) - 127);
  i = (i & 0x007FFFFFu) | 0x3F800000u;
  float m;
  std::memcpy(&m, &i, 4);
  return e + (-0.34484843f * m + 2.02466578f) * m - 1.67487759f;
}
}  // namespace

Eigen::Vector3f Scene::sampleRadiance(int id, double u, double v, double footprint_m) const {
  const Surface& s = surfaces_[id];
  const int n = static_cast<int>(s.mips.size());
  // Level of detail: one level per doubling of the footprint over the level-0 texel.
  float lod = footprint_m > 0 ? fastLog2(static_cast<float>(footprint_m / s.texel_m)) : 0.0f;
  lod = std::min(std::max(lod, 0.0f), static_cast<float>(n - 1));
  const int l0 = static_cast<int>(lod);
  const float f = lod - l0;
  // Trilinear, skipping the second level when its weight is negligible.
  int c0[3], c1[3];
  constexpr float k = static_cast<float>(kRadianceScale / (255.0 * 65536.0));
  const float uf = static_cast<float>(u), vf = static_cast<float>(v);
  if (f > 0.97f && l0 + 1 < n) {
    bilinear(s.mips[l0 + 1], uf * s.per_m_s[l0 + 1] - 0.5f, vf * s.per_m_r[l0 + 1] - 0.5f, c1);
    return {c1[0] * k, c1[1] * k, c1[2] * k};
  }
  bilinear(s.mips[l0], uf * s.per_m_s[l0] - 0.5f, vf * s.per_m_r[l0] - 0.5f, c0);
  if (f < 0.03f || l0 + 1 >= n) return {c0[0] * k, c0[1] * k, c0[2] * k};
  bilinear(s.mips[l0 + 1], uf * s.per_m_s[l0 + 1] - 0.5f, vf * s.per_m_r[l0 + 1] - 0.5f, c1);
  const float g = 1.0f - f;
  return {(g * c0[0] + f * c1[0]) * k, (g * c0[1] + f * c1[1]) * k, (g * c0[2] + f * c1[2]) * k};
}

double Scene::shade(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  double e = lighting_.ambient;
  for (const Light& l : lighting_.lights) {
    const Eigen::Vector3d d = l.position - p;
    const double r2 = d.squaredNorm();
    const double c = n.dot(d) / std::sqrt(r2);
    if (c > 0) e += l.power * c / (1.0 + 0.15 * r2);
  }
  return e;
}

// ------------------------------------------------------------------------------------------
namespace tex {

namespace {

inline int px(double m, double texel) { return static_cast<int>(std::lround(m / texel)); }

cv::Scalar randomColour(cv::RNG& rng, double sat_lo = 0.2, double sat_hi = 1.0, double val_lo = 0.15, double val_hi = 0.95) {
  const double h = rng.uniform(0.0, 6.0), s = rng.uniform(sat_lo, sat_hi), v = rng.uniform(val_lo, val_hi);
  const int i = static_cast<int>(h);
  const double f = h - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r, g, b;
  switch (i % 6) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
  return cv::Scalar(255 * b, 255 * g, 255 * r);
}

cv::Point2d randomPoint(cv::RNG& rng, const cv::Rect2d& r) {
  return {rng.uniform(r.x, r.x + r.width), rng.uniform(r.y, r.y + r.height)};
}

// Sub-texel drawing precision (cv drawing "shift" bits).
constexpr int kShift = 4;
constexpr double kSub = 1 << kShift;

cv::Point sub(const cv::Point2d& p_m, double texel) { return {static_cast<int>(std::lround(p_m.x / texel * kSub)), static_cast<int>(std::lround(p_m.y / texel * kSub))}; }

void fillRect(cv::Mat& img, const cv::Rect2d& r, double texel, const cv::Scalar& c) {
  const cv::Rect ri(px(r.x, texel), px(r.y, texel), std::max(1, px(r.x + r.width, texel) - px(r.x, texel)), std::max(1, px(r.y + r.height, texel) - px(r.y, texel)));
  cv::rectangle(img, ri & cv::Rect(0, 0, img.cols, img.rows), c, cv::FILLED);
}

void drawDisc(cv::Mat& img, const cv::Point2d& c_m, double r_m, double texel, const cv::Scalar& col) {
  cv::circle(img, sub(c_m, texel), std::max(1, static_cast<int>(std::lround(r_m / texel * kSub))), col, cv::FILLED, cv::LINE_AA, kShift);
}

void drawEllipse(cv::Mat& img, const cv::Point2d& c_m, double a_m, double b_m, double angle_deg, double texel, const cv::Scalar& col) {
  cv::ellipse(img, sub(c_m, texel), cv::Size(std::max(1, static_cast<int>(std::lround(a_m / texel * kSub))), std::max(1, static_cast<int>(std::lround(b_m / texel * kSub)))), angle_deg, 0, 360, col, cv::FILLED, cv::LINE_AA, kShift);
}

cv::Scalar offsetColour(const cv::Mat& img, const cv::Point2d& c_m, double texel, const cv::Scalar& off) {
  const int x = std::min(std::max(px(c_m.x, texel), 0), img.cols - 1), y = std::min(std::max(px(c_m.y, texel), 0), img.rows - 1);
  const cv::Vec3b v = img.at<cv::Vec3b>(y, x);
  return cv::Scalar(v[0] + off[0], v[1] + off[1], v[2] + off[2]);
}

void patternCells(cv::Mat& img, cv::RNG& rng, double texel, const cv::Rect2d& r) {
  const double cell = rng.uniform(0.025, 0.08);
  const int nx = std::max(1, static_cast<int>(r.width / cell)), ny = std::max(1, static_cast<int>(r.height / cell));
  const double cw = r.width / nx, ch = r.height / ny;
  std::vector<cv::Scalar> palette;
  const int np = rng.uniform(3, 7);
  for (int i = 0; i < np; ++i) palette.push_back(randomColour(rng, 0.1, 1.0, 0.1, 0.95));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) fillRect(img, cv::Rect2d(r.x + i * cw, r.y + j * ch, cw, ch), texel, palette[rng.uniform(0, np)]);
}

void patternDots(cv::Mat& img, cv::RNG& rng, double texel, const cv::Rect2d& r) {
  fillRect(img, r, texel, randomColour(rng, 0.0, 0.4, 0.5, 0.95));
  const int n = static_cast<int>(r.area() / rng.uniform(0.0015, 0.004));
  for (int i = 0; i < n; ++i) {
    const double rad = std::exp(rng.uniform(std::log(0.006), std::log(0.05)));
    cv::Point2d c = randomPoint(rng, cv::Rect2d(r.x + rad, r.y + rad, std::max(1e-3, r.width - 2 * rad), std::max(1e-3, r.height - 2 * rad)));
    drawDisc(img, c, rad, texel, randomColour(rng));
  }
}

void patternPolygons(cv::Mat& img, cv::RNG& rng, double texel, const cv::Rect2d& r) {
  fillRect(img, r, texel, randomColour(rng, 0.0, 0.5, 0.3, 0.9));
  const int n = static_cast<int>(r.area() / rng.uniform(0.004, 0.01));
  cv::Mat roi = img(cv::Rect(px(r.x, texel), px(r.y, texel), px(r.width, texel), px(r.height, texel)) & cv::Rect(0, 0, img.cols, img.rows));
  if (roi.empty()) return;
  const cv::Point2d o(px(r.x, texel) * texel, px(r.y, texel) * texel);
  for (int i = 0; i < n; ++i) {
    const cv::Point2d c = randomPoint(rng, r) - o;
    const double size = rng.uniform(0.02, 0.12);
    const int k = rng.uniform(3, 5);
    std::vector<cv::Point> pts;
    const double a0 = rng.uniform(0.0, 2 * CV_PI);
    for (int j = 0; j < k; ++j) {
      const double a = a0 + 2 * CV_PI * j / k + rng.uniform(-0.4, 0.4);
      pts.push_back(sub(c + cv::Point2d(std::cos(a), std::sin(a)) * size * rng.uniform(0.5, 1.0), texel));
    }
    cv::fillConvexPoly(roi, pts, randomColour(rng), cv::LINE_AA, kShift);
  }
}

void patternText(cv::Mat& img, cv::RNG& rng, double texel, const cv::Rect2d& r) {
  fillRect(img, r, texel, randomColour(rng, 0.0, 0.1, 0.85, 0.98));
  const cv::Scalar ink = randomColour(rng, 0.0, 0.6, 0.0, 0.3);
  const double line_h = rng.uniform(0.01, 0.025), margin = 0.03;
  // A title block, then lines of "words".
  double y = r.y + margin;
  const double title_h = line_h * 2.5;
  if (r.height > 4 * title_h) {
    double x = r.x + margin;
    while (x < r.x + r.width * 0.7) {
      const double w = rng.uniform(0.03, 0.12);
      fillRect(img, cv::Rect2d(x, y, w, title_h), texel, randomColour(rng, 0.5, 1.0, 0.2, 0.7));
      x += w + title_h * 0.6;
    }
    y += title_h * 1.8;
  }
  for (; y + line_h < r.y + r.height - margin; y += line_h * 1.8) {
    double x = r.x + margin;
    const double end = r.x + r.width - margin - rng.uniform(0.0, r.width * 0.3);
    while (x < end) {
      const double w = std::min(rng.uniform(0.01, 0.07), end - x);
      fillRect(img, cv::Rect2d(x, y, w, line_h), texel, ink);
      x += w + line_h * 0.7;
    }
  }
}

void patternPhoto(cv::Mat& img, cv::RNG& rng, double texel, const cv::Rect2d& r) {
  const cv::Rect ri = cv::Rect(px(r.x, texel), px(r.y, texel), std::max(1, px(r.width, texel)), std::max(1, px(r.height, texel))) & cv::Rect(0, 0, img.cols, img.rows);
  if (ri.area() == 0) return;
  cv::Mat roi = img(ri);
  roi.setTo(randomColour(rng, 0.2, 0.7, 0.3, 0.8));
  valueNoise(roi, rng, texel, std::max(r.width, r.height) / 2, 0.01, 70, 0.8);
  speckle(roi, rng, texel, 400, 0.004, 0.03, 90);
}

}  // namespace

cv::Mat canvas(double w_m, double h_m, double texel_m, const cv::Scalar& base) {
  return cv::Mat(std::max(1, px(h_m, texel_m)), std::max(1, px(w_m, texel_m)), CV_8UC3, base);
}

void valueNoise(cv::Mat& img, cv::RNG& rng, double texel, double coarse_m, double fine_m, double amp, double tint) {
  cv::Mat acc;
  img.convertTo(acc, CV_32FC3);
  int octave = 0;
  for (double cell = coarse_m; cell >= fine_m * 0.999; cell /= 2, ++octave) {
    const double cell_px = cell / texel;
    if (cell_px < 1.0) break;
    const int gw = static_cast<int>(std::ceil(img.cols / cell_px)) + 2, gh = static_cast<int>(std::ceil(img.rows / cell_px)) + 2;
    cv::Mat grid(gh, gw, CV_32FC3);
    for (int y = 0; y < gh; ++y)
      for (int x = 0; x < gw; ++x) {
        const float l = static_cast<float>(rng.gaussian(1.0));
        cv::Vec3f& g = grid.at<cv::Vec3f>(y, x);
        for (int c = 0; c < 3; ++c) g[c] = l + static_cast<float>(tint * rng.gaussian(1.0));
      }
    cv::Mat up;
    cv::resize(grid, up, cv::Size(static_cast<int>(gw * cell_px), static_cast<int>(gh * cell_px)), 0, 0, cv::INTER_CUBIC);
    acc += up(cv::Rect(0, 0, img.cols, img.rows)) * (amp * std::pow(0.7, octave));
  }
  acc.convertTo(img, CV_8UC3);
}

void speckle(cv::Mat& img, cv::RNG& rng, double texel, double per_m2, double r_min, double r_max, double contrast) {
  const double w = img.cols * texel, h = img.rows * texel;
  const int n = static_cast<int>(per_m2 * w * h);
  for (int i = 0; i < n; ++i) {
    const cv::Point2d c(rng.uniform(0.0, w), rng.uniform(0.0, h));
    const double a = std::exp(rng.uniform(std::log(r_min), std::log(r_max)));
    const double b = a * rng.uniform(0.4, 1.0);
    const double l = rng.uniform(-contrast, contrast);
    const cv::Scalar off(l + rng.uniform(-0.3, 0.3) * contrast, l + rng.uniform(-0.3, 0.3) * contrast, l + rng.uniform(-0.3, 0.3) * contrast);
    drawEllipse(img, c, a, b, rng.uniform(0.0, 180.0), texel, offsetColour(img, c, texel, off));
  }
}

void poster(cv::Mat& img, cv::RNG& rng, double texel, double x, double y, double w, double h) {
  const double frame = rng.uniform(0.008, 0.03);
  fillRect(img, cv::Rect2d(x, y, w, h), texel, randomColour(rng, 0.0, 0.5, 0.02, 0.95));
  const cv::Rect2d in(x + frame, y + frame, w - 2 * frame, h - 2 * frame);
  if (in.width <= 0.02 || in.height <= 0.02) return;
  switch (rng.uniform(0, 5)) {
    case 0: patternCells(img, rng, texel, in); break;
    case 1: patternDots(img, rng, texel, in); break;
    case 2: patternPolygons(img, rng, texel, in); break;
    case 3: patternText(img, rng, texel, in); break;
    default: patternPhoto(img, rng, texel, in); break;
  }
}

void posters(cv::Mat& img, cv::RNG& rng, double texel, double coverage, const std::vector<cv::Rect2d>& keep_out) {
  const double W = img.cols * texel, H = img.rows * texel;
  std::vector<cv::Rect2d> placed = keep_out;
  const size_t n_keep = placed.size();
  double covered = 0;
  for (int attempt = 0; attempt < 400 && covered < coverage * W * H; ++attempt) {
    const double w = std::min(rng.uniform(0.2, 0.9), W - 0.1), h = std::min(rng.uniform(0.2, 0.9), H - 0.1);
    if (w < 0.1 || h < 0.1) break;
    const cv::Rect2d r(rng.uniform(0.05, W - w - 0.05 + 1e-9), rng.uniform(0.05, H - h - 0.05 + 1e-9), w, h);
    const cv::Rect2d grown(r.x - 0.04, r.y - 0.04, r.width + 0.08, r.height + 0.08);
    bool ok = true;
    for (const auto& p : placed) ok = ok && (grown & p).area() <= 0;
    if (!ok) continue;
    poster(img, rng, texel, r.x, r.y, r.width, r.height);
    placed.push_back(r);
    covered += r.area();
  }
  (void)n_keep;
}

void tiles(cv::Mat& img, cv::RNG& rng, double texel, double tile_m, double contrast) {
  const double W = img.cols * texel, H = img.rows * texel;
  const double grout = std::max(texel, 0.006);
  for (double y = 0; y < H; y += tile_m)
    for (double x = 0; x < W; x += tile_m) {
      const double l = rng.uniform(-contrast / 2, contrast / 2);
      cv::Mat roi = img(cv::Rect(px(x, texel), px(y, texel), std::max(1, px(std::min(x + tile_m, W), texel) - px(x, texel)), std::max(1, px(std::min(y + tile_m, H), texel) - px(y, texel))) & cv::Rect(0, 0, img.cols, img.rows));
      if (!roi.empty()) roi += cv::Scalar(l, l, l);
    }
  for (double y = 0; y < H; y += tile_m) fillRect(img, cv::Rect2d(0, y, W, grout), texel, cv::Scalar(60, 60, 60) * (contrast / 60.0) + cv::Scalar(40, 40, 40));
  for (double x = 0; x < W; x += tile_m) fillRect(img, cv::Rect2d(x, 0, grout, H), texel, cv::Scalar(60, 60, 60) * (contrast / 60.0) + cv::Scalar(40, 40, 40));
}

void grain(cv::Mat& img, cv::RNG& rng, double texel, double contrast) {
  const double H = img.rows * texel, W = img.cols * texel;
  for (double y = 0; y < H;) {
    const double h = rng.uniform(0.002, 0.012);
    const double l = rng.uniform(-contrast, contrast);
    cv::Mat roi = img(cv::Rect(0, px(y, texel), img.cols, std::max(1, px(h, texel))) & cv::Rect(0, 0, img.cols, img.rows));
    if (!roi.empty()) roi += cv::Scalar(l * 0.6, l * 0.8, l);
    y += h + rng.uniform(0.004, 0.03);
  }
  // Knots: dark ellipses.
  const int knots = static_cast<int>(W * H * 3);
  for (int i = 0; i < knots; ++i) {
    const cv::Point2d c(rng.uniform(0.0, W), rng.uniform(0.0, H));
    drawEllipse(img, c, rng.uniform(0.01, 0.04), rng.uniform(0.004, 0.012), rng.uniform(-10.0, 10.0), texel, offsetColour(img, c, texel, cv::Scalar(-40, -45, -50)));
  }
}

void blank(cv::Mat& img, cv::RNG& rng, double texel, const cv::Rect2d& r, const cv::Scalar& base) {
  const cv::Rect ri = cv::Rect(px(r.x, texel), px(r.y, texel), std::max(1, px(r.width, texel)), std::max(1, px(r.height, texel))) & cv::Rect(0, 0, img.cols, img.rows);
  if (ri.area() == 0) return;
  cv::Mat roi = img(ri);
  roi.setTo(base);
  valueNoise(roi, rng, texel, 1.2, 0.6, 1.5, 0.1);
}

}  // namespace tex

}  // namespace rgbdvo::synth
