/// Synthetic bench, scenarios: named, seeded combinations of a room layout, a camera trajectory
/// (ground truth by construction), an exposure schedule and a motion-blur setting, each with its
/// designated hard segment. Nothing here renders: the trajectory and the segment are available
/// without any image work.
///
/// Frame i is taken at utime kStartUtime + round(i * 1e6 / 30) (30 Hz); the pose of frame i is
/// the trajectory evaluated at exactly that time (seconds = (utime - kStartUtime) * 1e-6).
#pragma once

#include "rgbdvo/core/trajectory.hpp"
#include "rgbdvo/drivers/synth_scene.hpp"

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace rgbdvo::synth {

constexpr int64_t kStartUtime = 1'000'000'000;  ///< utime of frame 0 (1000 s), microseconds
constexpr double kFrameRateHz = 30.0;

/// utime of frame i, microseconds.
int64_t frameUtime(int i);
/// Seconds since frame 0 of frame i (exactly what the trajectory is evaluated at).
double frameTime(int i);

/// Half-open frame range [begin, end).
struct FrameRange {
  int begin = 0;
  int end = 0;
  bool empty() const { return end <= begin; }
  bool contains(int i) const { return i >= begin && i < end; }
  int size() const { return empty() ? 0 : end - begin; }
};

/// Static description of a scenario.
struct ScenarioInfo {
  std::string name;
  std::string summary;        ///< one line
  int default_frames = 300;
  FrameRange hard;            ///< the designated hard segment (frames), empty if none
  std::string hard_what;      ///< what makes it hard
  double motion_blur_ms = 0;  ///< default exposure time for motion blur, milliseconds (0 = off)
};

/// All scenarios, in a stable order.
const std::vector<ScenarioInfo>& scenarioList();
std::vector<std::string> scenarioNames();
/// Throws std::invalid_argument "synthetic scenario 'X': unknown, expected one of ...".
const ScenarioInfo& scenarioInfo(const std::string& name);

/// A scenario instance: trajectory, exposure and scene, all deterministic from (name, seed).
class Scenario {
 public:
  /// Throws std::invalid_argument for an unknown name.
  Scenario(const std::string& name, uint64_t seed);
  ~Scenario();
  Scenario(Scenario&&) noexcept;
  Scenario& operator=(Scenario&&) noexcept;

  const ScenarioInfo& info() const { return *info_; }
  uint64_t seed() const { return seed_; }
  /// Camera-to-world pose at t seconds after frame 0 (smooth in t, any t >= 0).
  Eigen::Isometry3d pose(double t_s) const;
  /// Exposure gain at t (1 = nominal).
  double exposureGain(double t_s) const;
  /// Builds the room (textures generated here: about 0.5 s, some 35 MB).
  Scene buildScene() const;
  /// Poses of frames 0..frames-1 at their frame times.
  Trajectory groundTruth(int frames) const;

  struct Impl;

 private:
  const ScenarioInfo* info_;
  uint64_t seed_;
  std::unique_ptr<Impl> impl_;
};

/// Camera-to-world rotation from yaw (about world +Z, 0 = looking along +X), pitch (positive
/// looks up) and roll (about the optical axis), radians.
Eigen::Matrix3d lookRotation(double yaw, double pitch, double roll);

}  // namespace rgbdvo::synth
