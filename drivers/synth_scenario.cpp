#include "drivers/synth_scenario.hpp"

#include "drivers/synth_render.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <functional>
#include <stdexcept>

namespace rgbdvo::synth {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Room of every scenario: 5 x 4 m, 2.6 m high, world +Z up, origin at a floor corner.
const Aabb kRoom{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(5.0, 4.0, 2.6)};

// Surface ids of the room (see synth_scene.hpp).
constexpr int kWallX0 = 0, kWallX1 = 1, kWallY0 = 2, kWallY1 = 3, kFloor = 4, kCeiling = 5;

enum class Layout { kFurnished, kBareEastWall };

// low-texture pans (fractional frame numbers): turning to the bare wall over [kIn0, kIn0 +
// kPanFrames], back over [kOut0, kOut0 + kPanFrames]. Calibrated (bench_synth --keypoints
// --scenario low-texture --per-frame) so that the dense posters by the corners leave the view
// between frames 99 and 100 and come back between 159 and 160; test_synth checks it.
constexpr double kIn0 = 73.0, kOut0 = 146.0, kPanFrames = 40.0;

double smootherstep(double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  return x * x * x * (x * (x * 6 - 15) + 10);
}

// A sum of sines: sum_k amp_k sin(2 pi t / period_k + phase_k).
struct Sines {
  struct Term {
    double amp, period, phase;
  };
  std::vector<Term> terms;
  double operator()(double t) const {
    double v = 0;
    for (const Term& k : terms) v += k.amp * std::sin(2 * kPi * t / k.period + k.phase);
    return v;
  }
};

Sines sines(cv::RNG& rng, std::initializer_list<std::pair<double, double>> amp_period) {
  Sines s;
  for (const auto& [a, p] : amp_period) s.terms.push_back({a, p, rng.uniform(0.0, 2 * kPi)});
  return s;
}

// Hand-held motion: position and yaw/pitch/roll as sums of incommensurate sines around a centre.
struct HandHeld {
  Eigen::Vector3d centre{2.5, 2.0, 1.4};
  Sines x, y, z, yaw, pitch, roll;
  double yaw0 = 0, yaw_rate = 0, pitch0 = -12 * kDeg;

  Eigen::Vector3d position(double t) const { return centre + Eigen::Vector3d(x(t), y(t), z(t)); }
  double yawAt(double t) const { return yaw0 + yaw_rate * t + yaw(t); }
  Eigen::Isometry3d pose(double t) const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = lookRotation(yawAt(t), pitch0 + pitch(t), roll(t));
    T.translation() = position(t);
    return T;
  }
};

HandHeld handHeld(cv::RNG& rng, double speed_scale, double yaw_rate_deg) {
  HandHeld h;
  h.x = sines(rng, {{0.50 * speed_scale, 9.1}, {0.07 * speed_scale, 2.7}});
  h.y = sines(rng, {{0.38 * speed_scale, 7.3}, {0.06 * speed_scale, 2.1}});
  h.z = sines(rng, {{0.12 * speed_scale, 5.3}, {0.025 * speed_scale, 1.7}});
  h.yaw0 = rng.uniform(-kPi, kPi);
  h.yaw_rate = yaw_rate_deg * kDeg * (rng.uniform(0, 2) ? 1 : -1);
  h.yaw = sines(rng, {{22 * kDeg, 6.1}, {4 * kDeg, 1.9}});
  h.pitch = sines(rng, {{7 * kDeg, 4.7}, {1.5 * kDeg, 1.3}});
  h.roll = sines(rng, {{4 * kDeg, 5.9}, {1.0 * kDeg, 1.1}});
  return h;
}

}  // namespace

struct Scenario::Impl {
  Layout layout = Layout::kFurnished;
  std::function<Eigen::Isometry3d(double)> pose;
  std::function<double(double)> gain = [](double) { return 1.0; };
};

int64_t frameUtime(int i) { return kStartUtime + static_cast<int64_t>(std::llround(i * 1e6 / kFrameRateHz)); }
double frameTime(int i) { return static_cast<double>(frameUtime(i) - kStartUtime) * 1e-6; }

Eigen::Matrix3d lookRotation(double yaw, double pitch, double roll) {
  // At yaw = pitch = roll = 0 the camera looks along world +X: camera +X (right) = world -Y,
  // camera +Y (down) = world -Z, camera +Z (forward) = world +X.
  Eigen::Matrix3d R0;
  R0.col(0) = Eigen::Vector3d(0, -1, 0);
  R0.col(1) = Eigen::Vector3d(0, 0, -1);
  R0.col(2) = Eigen::Vector3d(1, 0, 0);
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitY())).toRotationMatrix() * R0 *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

const std::vector<ScenarioInfo>& scenarioList() {
  static const std::vector<ScenarioInfo> k{
      {"textured", "easy: furnished, richly textured room, hand-held motion at about 0.25 m/s and 20 deg/s", 300, {}, "", 0},
      {"fast-rotation", "hand-held in the furnished room with a burst of fast shaking rotation (peak about 180 deg/s), motion blur on", 300, {100, 160},
       "yaw/pitch shaking burst, peak about 180 deg/s (6 deg/frame), 10 ms motion blur", 10},
      {"low-texture", "the camera turns from textured walls to a bare wall (and back), blank view in the segment", 300, {100, 160},
       "camera faces the bare east wall: no textured surface in view", 0},
      {"lighting", "hand-held in the furnished room with exposure changes: dimming, auto-exposure jumps, over-exposure", 300, {100, 200},
       "exposure gain 1 -> 0.4 (dim, flicker) -> jump 0.8 -> 1.8 (saturated) -> jump 1.2 -> 1", 0},
      {"robot", "planar robot motion: camera 0.6 m above the floor, level, driving an ellipse at about 0.3 m/s", 300, {}, "", 0},
  };
  return k;
}

std::vector<std::string> scenarioNames() {
  std::vector<std::string> n;
  for (const auto& s : scenarioList()) n.push_back(s.name);
  return n;
}

const ScenarioInfo& scenarioInfo(const std::string& name) {
  for (const auto& s : scenarioList())
    if (s.name == name) return s;
  std::string known;
  for (const auto& s : scenarioList()) known += (known.empty() ? "" : ", ") + s.name;
  throw std::invalid_argument("synthetic scenario '" + name + "': unknown, expected one of " + known);
}

Scenario::~Scenario() = default;
Scenario::Scenario(Scenario&&) noexcept = default;
Scenario& Scenario::operator=(Scenario&&) noexcept = default;

Scenario::Scenario(const std::string& name, uint64_t seed) : info_(&scenarioInfo(name)), seed_(seed), impl_(std::make_unique<Impl>()) {
  // One RNG stream per scenario and seed for the motion; the scene has its own (buildScene).
  cv::RNG rng(mix64(mix64(seed) ^ std::hash<std::string>{}(name)));
  Impl& im = *impl_;
  if (name == "textured") {
    const HandHeld h = handHeld(rng, 0.8, 10);
    im.pose = [h](double t) { return h.pose(t); };
  } else if (name == "lighting") {
    const HandHeld h = handHeld(rng, 0.8, 10);
    im.pose = [h](double t) { return h.pose(t); };
    const double flicker_phase = rng.uniform(0.0, 2 * kPi);
    im.gain = [flicker_phase](double t) {
      const double f = t * kFrameRateHz;  // frame number, fractional
      auto ramp = [&](double f0, double f1, double a, double b) { return a + (b - a) * smootherstep((f - f0) / (f1 - f0)); };
      const double drift = 1.0 + 0.04 * std::sin(2 * kPi * t / 7.0);
      if (f < 100 || f >= 200) return drift;
      if (f < 120) return ramp(100, 120, 1.0, 0.4);
      if (f < 140) return 0.4 * (1.0 + 0.08 * std::sin(2 * kPi * 5.0 * t + flicker_phase));  // dim light flickering
      if (f < 150) return 0.8;                                                                 // auto-exposure jump
      if (f < 165) return ramp(150, 165, 0.8, 1.8);
      if (f < 180) return 1.8;                                                                 // over-exposed
      return ramp(180, 200, 1.2, drift);                                                       // jump down, then settle
    };
  } else if (name == "fast-rotation") {
    const HandHeld h = handHeld(rng, 0.8, 8);
    const double t0 = frameTime(100), t1 = frameTime(160);
    const double ph = rng.uniform(0.0, 2 * kPi);
    im.pose = [h, t0, t1, ph](double t) {
      Eigen::Isometry3d T = h.pose(t);
      if (t > t0 && t < t1) {
        // Hann-windowed shaking: yaw 30 deg at 0.95 Hz, pitch 12 deg at 1.3 Hz.
        const double w = std::pow(std::sin(kPi * (t - t0) / (t1 - t0)), 2);
        const double dyaw = w * 30 * kDeg * std::sin(2 * kPi * 0.95 * (t - t0));
        const double dpitch = w * 12 * kDeg * std::sin(2 * kPi * 1.3 * (t - t0) + ph);
        T.linear() = Eigen::AngleAxisd(dyaw, Eigen::Vector3d::UnitZ()) * T.linear() * Eigen::AngleAxisd(dpitch, Eigen::Vector3d::UnitX());
      }
      return T;
    };
  } else if (name == "robot") {
    // Ellipse around the room centre, semi-axes 0.9 x 0.6 m, heading along the path.
    const double ph = rng.uniform(0.0, 2 * kPi), dir = rng.uniform(0, 2) ? 1.0 : -1.0;
    const double omega = dir * 2 * kPi / 16.0;  // one lap in 16 s: mean speed about 0.3 m/s
    const Sines wobble = sines(rng, {{0.05, 3.7}});
    im.pose = [ph, omega, wobble](double t) {
      const double a = 0.9, b = 0.6;
      const double th = ph + omega * t + wobble(t);
      const Eigen::Vector3d p(2.5 + a * std::cos(th), 2.0 + b * std::sin(th), 0.6);
      const double dth = omega;  // sign of the travel direction
      const Eigen::Vector2d tangent(-a * std::sin(th) * dth, b * std::cos(th) * dth);
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = lookRotation(std::atan2(tangent.y(), tangent.x()), 0.0, 0.0);
      T.translation() = p;
      return T;
    };
  } else if (name == "low-texture") {
    im.layout = Layout::kBareEastWall;
    // Textured part: hand-held near (2.6, 2.0, 1.35) looking around the south (y = 0) wall; the
    // bare part: 1.8 m in front of the east (x = 5) wall, looking at it. Quick pans between them
    // are timed so that the last textured pixel leaves the view between frames 99 and 100 and the
    // first one comes back between frames 159 and 160.
    // The motion is the same for every seed (fixed phases), so that the segment boundaries hold
    // for any seed; the seed adds only a small tremor (0.2 deg, 3 mm) besides textures and noise.
    cv::RNG fixed(0x10E7E);
    const Sines jx = sines(fixed, {{0.25, 8.3}, {0.03, 2.3}}), jy = sines(fixed, {{0.2, 6.7}, {0.03, 1.9}}), jz = sines(fixed, {{0.06, 5.1}});
    const Sines jyaw = sines(fixed, {{14 * kDeg, 5.3}, {3 * kDeg, 1.7}}), jpitch = sines(fixed, {{5 * kDeg, 4.1}}), jroll = sines(fixed, {{3 * kDeg, 5.7}});
    const Sines byaw = sines(fixed, {{3 * kDeg, 4.3}}), bpitch = sines(fixed, {{2 * kDeg, 3.9}}), bx = sines(fixed, {{0.06, 4.9}}), by = sines(fixed, {{0.1, 5.9}});
    const Sines tyaw = sines(rng, {{0.2 * kDeg, 1.3}}), tpitch = sines(rng, {{0.2 * kDeg, 1.1}}), tpos = sines(rng, {{0.003, 1.7}});
    const double in0 = kIn0 / kFrameRateHz, in1 = (kIn0 + kPanFrames) / kFrameRateHz, out0 = kOut0 / kFrameRateHz, out1 = (kOut0 + kPanFrames) / kFrameRateHz;
    im.pose = [=](double t) {
      const double s = smootherstep((t - in0) / (in1 - in0)) - smootherstep((t - out0) / (out1 - out0));  // 0 textured, 1 bare
      const Eigen::Vector3d p_tex(2.6 + jx(t), 2.0 + jy(t), 1.35 + jz(t) + tpos(t));
      const Eigen::Vector3d p_bare(3.2 + bx(t), 2.0 + by(t), 1.35 + tpos(t));
      const double yaw_tex = -105 * kDeg + jyaw(t) + tyaw(t), yaw_bare = 2 * kDeg + byaw(t) + tyaw(t);
      const double pitch_tex = -10 * kDeg + jpitch(t) + tpitch(t), pitch_bare = bpitch(t) + tpitch(t);
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation() = (1 - s) * p_tex + s * p_bare;
      T.linear() = lookRotation((1 - s) * yaw_tex + s * yaw_bare, (1 - s) * pitch_tex + s * pitch_bare, (1 - s) * jroll(t));
      return T;
    };
  }
}

Eigen::Isometry3d Scenario::pose(double t) const { return impl_->pose(t); }
double Scenario::exposureGain(double t) const { return impl_->gain(t); }

Trajectory Scenario::groundTruth(int frames) const {
  Trajectory out;
  out.reserve(static_cast<size_t>(std::max(frames, 0)));
  for (int i = 0; i < frames; ++i) {
    StampedPose p;
    p.t_s = static_cast<double>(frameUtime(i)) * 1e-6;
    p.T_world_cam = pose(frameTime(i));
    out.push_back(p);
  }
  return out;
}

// ------------------------------------------------------------------------------------------
namespace {

constexpr double kTexel = 0.003;

cv::Scalar pastel(cv::RNG& rng) {
  const double v = rng.uniform(150.0, 215.0);
  return cv::Scalar(v + rng.uniform(-25.0, 25.0), v + rng.uniform(-20.0, 20.0), v + rng.uniform(-25.0, 25.0));
}

cv::Mat wallTexture(cv::RNG& rng, double w, double h, double coverage, const std::vector<cv::Rect2d>& keep_out = {}) {
  cv::Mat t = tex::canvas(w, h, kTexel, pastel(rng));
  tex::valueNoise(t, rng, kTexel, 1.0, 0.05, 10, 0.3);
  tex::speckle(t, rng, kTexel, 120, 0.002, 0.012, 35);
  tex::posters(t, rng, kTexel, coverage, keep_out);
  return t;
}

cv::Mat floorTexture(cv::RNG& rng, double w, double h) {
  const bool wood = rng.uniform(0, 2) == 1;
  cv::Mat t = tex::canvas(w, h, kTexel, wood ? cv::Scalar(70, 110, 150) : cv::Scalar(120, 125, 128));
  tex::valueNoise(t, rng, kTexel, 0.8, 0.02, 14, 0.2);
  if (wood) tex::grain(t, rng, kTexel, 25);
  else tex::tiles(t, rng, kTexel, 0.5, 30);
  tex::speckle(t, rng, kTexel, 250, 0.002, 0.01, 40);
  // A rug and papers: a few floor posters.
  tex::posters(t, rng, kTexel, 0.15);
  return t;
}

cv::Mat ceilingTexture(cv::RNG& rng, double w, double h, double texel) {
  cv::Mat t = tex::canvas(w, h, texel, cv::Scalar(215, 218, 220));
  tex::valueNoise(t, rng, texel, 1.0, 0.05, 6, 0.1);
  tex::speckle(t, rng, texel, 40, 0.006, 0.02, 25);
  // Light panels with dark frames, and ventilation grilles.
  for (int i = 0; i < 4; ++i) {
    const double pw = 0.6, ph = 0.6, x = rng.uniform(0.3, w - pw - 0.3), y = rng.uniform(0.3, h - ph - 0.3);
    cv::rectangle(t, cv::Rect(static_cast<int>((x - 0.02) / texel), static_cast<int>((y - 0.02) / texel), static_cast<int>((pw + 0.04) / texel), static_cast<int>((ph + 0.04) / texel)), cv::Scalar(90, 90, 90), cv::FILLED);
    cv::rectangle(t, cv::Rect(static_cast<int>(x / texel), static_cast<int>(y / texel), static_cast<int>(pw / texel), static_cast<int>(ph / texel)), cv::Scalar(250, 250, 250), cv::FILLED);
  }
  return t;
}

cv::Mat boxTexture(cv::RNG& rng, double w, double h) {
  const int kind = rng.uniform(0, 3);
  cv::Scalar base = kind == 0 ? cv::Scalar(60, 100, 140) : kind == 1 ? cv::Scalar(rng.uniform(40, 200), rng.uniform(40, 200), rng.uniform(40, 200)) : cv::Scalar(90, 140, 175);
  cv::Mat t = tex::canvas(w, h, kTexel, base);
  tex::valueNoise(t, rng, kTexel, 0.5, 0.02, 12, 0.25);
  if (kind == 0) tex::grain(t, rng, kTexel, 30);
  tex::speckle(t, rng, kTexel, 200, 0.002, 0.01, 45);
  if (w > 0.25 && h > 0.25) tex::posters(t, rng, kTexel, 0.35);
  return t;
}


}  // namespace

Scene Scenario::buildScene() const {
  cv::RNG rng(mix64(mix64(seed_ ^ 0x5CE7E) ^ std::hash<std::string>{}(info_->name)));
  Lighting lighting;
  lighting.ambient = 0.5;
  lighting.lights = {{Eigen::Vector3d(1.6, 2.0, 2.5), 0.55}, {Eigen::Vector3d(3.6, 2.0, 2.5), 0.45}};
  Scene scene(kRoom, lighting);
  const Layout layout = impl_->layout;
  std::vector<Aabb> boxes;
  auto box = [&](double x0, double y0, double z0, double x1, double y1, double z1) { boxes.push_back({Eigen::Vector3d(x0, y0, z0), Eigen::Vector3d(x1, y1, z1)}); };
  box(0.5, 0.0, 0.0, 1.7, 0.5, 0.9);     // cabinet on the south wall
  box(0.8, 0.1, 0.9, 1.15, 0.4, 1.2);    // box on the cabinet
  box(2.6, 3.55, 0.0, 3.9, 4.0, 1.9);    // shelf on the north wall
  box(0.0, 2.9, 0.0, 0.6, 3.7, 1.9);     // tall cupboard on the west wall
  box(1.1, 2.8, 0.0, 1.55, 3.25, 0.45);  // crate
  box(2.0, 0.9, 0.0, 2.35, 1.25, 0.3);   // low box
  if (layout == Layout::kFurnished) {
    box(3.4, 0.0, 0.0, 4.9, 0.75, 0.75);     // desk block in the south-east corner
    box(3.9, 0.15, 0.75, 4.4, 0.3, 1.15);    // monitor on the desk
    box(4.25, 1.6, 0.0, 4.75, 2.2, 0.5);     // crate by the east wall
  }
  for (const Aabb& b : boxes) scene.addBox(b);

  const Eigen::Vector3d size = kRoom.hi - kRoom.lo;
  // Room faces: x walls have (s, r) = (y, z), y walls (x, z), floor and ceiling (x, y).
  scene.setTexture(kWallX0, wallTexture(rng, size.y(), size.z(), 0.45));
  if (layout == Layout::kFurnished) {
    scene.setTexture(kWallX1, wallTexture(rng, size.y(), size.z(), 0.45));
    scene.setTexture(kWallY0, wallTexture(rng, size.x(), size.z(), 0.45));
    scene.setTexture(kWallY1, wallTexture(rng, size.x(), size.z(), 0.45));
    scene.setTexture(kFloor, floorTexture(rng, size.x(), size.y()));
    scene.setTexture(kCeiling, ceilingTexture(rng, size.x(), size.y(), 0.006));
  } else {
    // The bare east wall, with a bare strip of floor and ceiling in front of it; the south and
    // north walls carry densely patterned posters up to the corners (x = 4.3 .. 5).
    const cv::Scalar bare = pastel(rng);
    cv::Mat east = tex::canvas(size.y(), size.z(), kTexel, bare);
    tex::blank(east, rng, kTexel, cv::Rect2d(0, 0, size.y(), size.z()), bare);
    scene.setTexture(kWallX1, east, false);
    const cv::Rect2d band(4.3, 0.0, 0.7, size.z());  // (s, r) = (x, z) on the y walls
    for (int id : {kWallY0, kWallY1}) {
      cv::Mat w = wallTexture(rng, size.x(), size.z(), 0.45, {band});
      for (double s = band.x + 0.03; s + 0.3 <= band.x + band.width; s += 0.34)
        for (double r = 0.05; r + 0.3 <= band.height; r += 0.34) tex::poster(w, rng, kTexel, s, r, 0.32, 0.32);
      scene.setTexture(id, w);
    }
    cv::Mat floor = floorTexture(rng, size.x(), size.y());
    const cv::Rect2d bare_strip(3.4, 0, 1.6, size.y());  // (s, r) = (x, y) on floor and ceiling
    tex::blank(floor, rng, kTexel, bare_strip, cv::Scalar(120, 125, 128));
    scene.setTexture(kFloor, floor);
    scene.markBlank(kFloor, bare_strip);
    cv::Mat ceil = ceilingTexture(rng, 3.4, size.y(), 0.006);
    cv::Mat ceil_full = tex::canvas(size.x(), size.y(), 0.006, cv::Scalar(215, 218, 220));
    tex::blank(ceil_full, rng, 0.006, cv::Rect2d(0, 0, size.x(), size.y()), cv::Scalar(215, 218, 220));
    ceil.copyTo(ceil_full(cv::Rect(0, 0, ceil.cols, ceil.rows)));
    scene.setTexture(kCeiling, ceil_full);
    scene.markBlank(kCeiling, cv::Rect2d(3.4, 0, 1.6, size.y()));
  }
  for (int b = 0; b < scene.boxCount(); ++b) {
    const Aabb& bx = scene.box(b);
    for (int f = 0; f < 6; ++f) {
      const int id = 6 * (b + 1) + f, axis = f / 2;
      const int as = surfaceAxisS(axis), ar = surfaceAxisR(axis);
      const double w = bx.hi[as] - bx.lo[as], h = bx.hi[ar] - bx.lo[ar];
      scene.setTexture(id, boxTexture(rng, w, h));
    }
  }
  return scene;
}

}  // namespace rgbdvo::synth
