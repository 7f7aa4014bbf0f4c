#include "fake_scene.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace rgbdvo::fake {

namespace {

constexpr double kTexelM = 0.005;  // texture resolution: 5 mm per texel

uint64_t mix64(uint64_t x) {  // splitmix64 finaliser
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
double hash01(int64_t i, int64_t j, uint64_t seed) {
  const uint64_t h = mix64(mix64(mix64(seed) ^ static_cast<uint64_t>(i)) ^ static_cast<uint64_t>(j));
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}
double smooth(double f) { return f * f * (3.0 - 2.0 * f); }

}  // namespace

struct FakeScene::Face {
  int axis = 0;          // plane normal axis
  int a1 = 1, a2 = 2;    // in-plane axes (texture u, v)
  double lo1 = 0, lo2 = 0, ext1 = 0, ext2 = 0;  // metres
  int tw = 0, th = 0;    // texels
  std::vector<uint8_t> tex;  // tw*th*3, RGB

  void build(uint64_t seed, const std::array<double, 3>& tint) {
    tw = static_cast<int>(std::ceil(ext1 / kTexelM)) + 2;
    th = static_cast<int>(std::ceil(ext2 / kTexelM)) + 2;
    tex.resize(static_cast<size_t>(tw) * th * 3);
    // Value-noise octaves from precomputed lattices (hashing per texel would take seconds).
    struct Octave {
      double cell, amp;
      int nx = 0, ny = 0;
      std::vector<double> lattice;
      double at(double u, double v) const {
        const double x = u / cell, y = v / cell;
        const int i = static_cast<int>(x), j = static_cast<int>(y);
        const double sx = smooth(x - i), sy = smooth(y - j);
        const double* r0 = &lattice[static_cast<size_t>(j) * nx + i];
        const double* r1 = r0 + nx;
        return (r0[0] + (r0[1] - r0[0]) * sx) * (1 - sy) + (r1[0] + (r1[1] - r1[0]) * sx) * sy;
      }
    };
    std::array<Octave, 3> oct{{{0.20, 0.50, 0, 0, {}}, {0.06, 0.30, 0, 0, {}}, {0.02, 0.20, 0, 0, {}}}};
    for (size_t k = 0; k < oct.size(); ++k) {
      Octave& o = oct[k];
      o.nx = static_cast<int>(tw * kTexelM / o.cell) + 2;
      o.ny = static_cast<int>(th * kTexelM / o.cell) + 2;
      o.lattice.resize(static_cast<size_t>(o.nx) * o.ny);
      for (int j = 0; j < o.ny; ++j)
        for (int i = 0; i < o.nx; ++i) o.lattice[static_cast<size_t>(j) * o.nx + i] = hash01(i, j, seed + k);
    }
    // One disk per 25 cm cell (70 % of the cells), fully inside its cell.
    constexpr double kDiskCell = 0.25;
    struct Disk {
      bool on;
      double cx, cy, r, value;
    };
    const int dnx = static_cast<int>(tw * kTexelM / kDiskCell) + 1, dny = static_cast<int>(th * kTexelM / kDiskCell) + 1;
    std::vector<Disk> disks(static_cast<size_t>(dnx) * dny);
    for (int cj = 0; cj < dny; ++cj)
      for (int ci = 0; ci < dnx; ++ci) {
        Disk& d = disks[static_cast<size_t>(cj) * dnx + ci];
        d.on = hash01(ci, cj, seed + 10) < 0.7;
        d.r = 0.025 + 0.035 * hash01(ci, cj, seed + 11);
        d.cx = (ci + 0.5) * kDiskCell + (hash01(ci, cj, seed + 12) - 0.5) * (kDiskCell - 2 * d.r - 0.01);
        d.cy = (cj + 0.5) * kDiskCell + (hash01(ci, cj, seed + 13) - 0.5) * (kDiskCell - 2 * d.r - 0.01);
        d.value = hash01(ci, cj, seed + 14) < 0.5 ? 0.08 : 0.95;
      }
    for (int y = 0; y < th; ++y) {
      for (int x = 0; x < tw; ++x) {
        const double u = x * kTexelM, v = y * kTexelM;
        double g = oct[0].amp * oct[0].at(u, v) + oct[1].amp * oct[1].at(u, v) + oct[2].amp * oct[2].at(u, v);
        g = 0.5 + 1.4 * (g - 0.5);
        const Disk& d = disks[static_cast<size_t>(v / kDiskCell) * dnx + static_cast<size_t>(u / kDiskCell)];
        if (d.on) {
          const double w = std::clamp((d.r - std::hypot(u - d.cx, v - d.cy)) / kTexelM + 0.5, 0.0, 1.0);  // 1-texel soft edge
          g = g * (1 - w) + d.value * w;
        }
        g = std::clamp(g, 0.0, 1.0);
        for (int k = 0; k < 3; ++k)
          tex[(static_cast<size_t>(y) * tw + x) * 3 + k] = static_cast<uint8_t>(std::lround(255.0 * g * tint[k]));
      }
    }
  }

  void sample(const Eigen::Vector3d& p, uint8_t* out) const {
    const double s = std::clamp(p[a1] - lo1, 0.0, ext1) / kTexelM;
    const double t = std::clamp(p[a2] - lo2, 0.0, ext2) / kTexelM;
    const int x0 = std::min(static_cast<int>(s), tw - 2), y0 = std::min(static_cast<int>(t), th - 2);
    const double fx = s - x0, fy = t - y0;
    const uint8_t* r0 = &tex[(static_cast<size_t>(y0) * tw + x0) * 3];
    const uint8_t* r1 = r0 + static_cast<size_t>(tw) * 3;
    for (int k = 0; k < 3; ++k) {
      const double top = r0[k] + (r0[k + 3] - r0[k]) * fx;
      const double bot = r1[k] + (r1[k + 3] - r1[k]) * fx;
      out[k] = static_cast<uint8_t>(top + (bot - top) * fy + 0.5);
    }
  }
};

namespace {

struct Box {
  Eigen::Vector3d lo, hi;
};
// Room interior and two obstacles (+Y is down: the floor is y = +1.5).
const Box kRoom{{-2.0, -1.5, -1.0}, {2.0, 1.5, 3.5}};
const std::array<Box, 2> kBoxes{{{{-0.9, 0.3, 1.9}, {-0.1, 1.5, 2.6}}, {{0.6, -0.4, 2.8}, {1.2, 0.2, 3.5}}}};

}  // namespace

Eigen::Isometry3d fakeTrajectory(double t) {
  const Eigen::Vector3d p(0.30 * std::sin(0.5 * t), 0.12 * std::sin(0.8 * t + 0.3), 0.25 * std::sin(0.35 * t));
  const double yaw = 0.20 * std::sin(0.4 * t), pitch = 0.08 * std::sin(0.7 * t + 1.0), roll = 0.05 * std::sin(0.5 * t);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  T.translation() = p;
  return T;
}

FakeScene::FakeScene() : faces_(new std::vector<Face>) {
  const std::array<std::array<double, 3>, 6> tints{{{1.0, 0.9, 0.8}, {0.8, 0.9, 1.0}, {0.9, 1.0, 0.85},
                                                   {1.0, 0.85, 0.9}, {0.85, 0.85, 1.0}, {1.0, 1.0, 0.8}}};
  auto addFaces = [&](const Box& b, uint64_t seed) {
    for (int axis = 0; axis < 3; ++axis) {
      for (int side = 0; side < 2; ++side) {
        Face f;
        f.axis = axis;
        f.a1 = (axis + 1) % 3;
        f.a2 = (axis + 2) % 3;
        f.lo1 = b.lo[f.a1];
        f.lo2 = b.lo[f.a2];
        f.ext1 = b.hi[f.a1] - b.lo[f.a1];
        f.ext2 = b.hi[f.a2] - b.lo[f.a2];
        const int idx = axis * 2 + side;
        f.build(seed + 100 * idx, tints[idx]);
        faces_->push_back(std::move(f));
      }
    }
  };
  addFaces(kRoom, 1000);
  for (size_t k = 0; k < kBoxes.size(); ++k) addFaces(kBoxes[k], 5000 + 1000 * k);
}

FakeScene::~FakeScene() { delete faces_; }

const FakeScene& FakeScene::instance() {
  static const FakeScene scene;
  return scene;
}

void FakeScene::render(double t_s, int w, int h, float* depth_m, uint8_t* rgb) const {
  const Eigen::Isometry3d T = fakeTrajectory(t_s);
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d o = T.translation();
  const double fx = fakeFx(w), fy = fakeFy(h), cx = (w - 1) / 2.0, cy = (h - 1) / 2.0;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Per-frame constants: plane offsets from the camera centre.
  const Eigen::Vector3d room_lo = kRoom.lo - o, room_hi = kRoom.hi - o;
  std::array<Eigen::Vector3d, kBoxes.size()> box_lo, box_hi;
  for (size_t k = 0; k < kBoxes.size(); ++k) box_lo[k] = kBoxes[k].lo - o, box_hi[k] = kBoxes[k].hi - o;
  for (int v = 0; v < h; ++v) {
    const Eigen::Vector3d row = R.col(1) * ((v - cy) / fy) + R.col(2);
    for (int u = 0; u < w; ++u) {
      // Ray with camera-frame direction (x, y, 1): its parameter at a hit is the depth z.
      const Eigen::Vector3d d = row + R.col(0) * ((u - cx) / fx);
      double inv[3];
      for (int a = 0; a < 3; ++a) inv[a] = std::abs(d[a]) > 1e-12 ? 1.0 / d[a] : 0.0;
      double t = kInf;
      int face = -1;
      for (int a = 0; a < 3; ++a) {  // leaving the room
        if (inv[a] == 0.0) continue;
        const bool up = d[a] > 0;
        const double ta = (up ? room_hi[a] : room_lo[a]) * inv[a];
        if (ta < t) t = ta, face = a * 2 + (up ? 1 : 0);
      }
      for (size_t k = 0; k < kBoxes.size(); ++k) {  // entering a box (slab method)
        double tmin = -kInf, tmax = kInf;
        int enter = -1;
        bool miss = false;
        for (int a = 0; a < 3 && !miss; ++a) {
          if (inv[a] == 0.0) {
            if (box_lo[k][a] > 0 || box_hi[k][a] < 0) miss = true;
            continue;
          }
          double t1 = box_lo[k][a] * inv[a], t2 = box_hi[k][a] * inv[a];
          int side = 0;
          if (t1 > t2) std::swap(t1, t2), side = 1;
          if (t1 > tmin) tmin = t1, enter = a * 2 + side;
          tmax = std::min(tmax, t2);
          if (tmin > tmax) miss = true;
        }
        if (!miss && enter >= 0 && tmin > 0 && tmin < t) t = tmin, face = static_cast<int>(6 + 6 * k) + enter;
      }
      const size_t i = static_cast<size_t>(v) * w + u;
      if (face < 0 || !(t > 0) || t == kInf) {
        if (depth_m) depth_m[i] = 0.f;
        if (rgb) rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = 0;
        continue;
      }
      if (depth_m) depth_m[i] = static_cast<float>(t);
      if (rgb) (*faces_)[face].sample(o + t * d, rgb + 3 * i);
    }
  }
}

}  // namespace rgbdvo::fake
