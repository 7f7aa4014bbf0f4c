/// Stamped camera-to-world poses and the TUM trajectory text format
/// ("timestamp tx ty tz qx qy qz qw", seconds and metres, one pose per line, '#' comments).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace rgbdvo {

struct StampedPose {
  double t_s = 0;  ///< seconds (TUM); utime = t_s * 1e6
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
};
using Trajectory = std::vector<StampedPose>;

/// Reads a TUM trajectory. Throws std::runtime_error "PATH:LINE: expected 'timestamp tx ty tz qx
/// qy qz qw'" (or "PATH: no such file") on bad input. Quaternions are normalised; a quaternion
/// whose norm is far from 1 (|n - 1| > 0.01) is an error.
Trajectory readTumTrajectory(const std::string& path);

/// One TUM line (no newline), 6 decimals for time, 9 significant for the rest.
std::string formatTumPose(double t_s, const Eigen::Isometry3d& T_world_cam);

/// Writes a whole trajectory. Throws std::runtime_error when the file cannot be written.
void writeTumTrajectory(const std::string& path, const Trajectory& traj);

/// Appends poses line by line and flushes each, so a run that stops early keeps what it wrote.
class TumTrajectoryWriter {
 public:
  explicit TumTrajectoryWriter(const std::string& path);  ///< throws when the file cannot be opened
  ~TumTrajectoryWriter();
  TumTrajectoryWriter(const TumTrajectoryWriter&) = delete;
  TumTrajectoryWriter& operator=(const TumTrajectoryWriter&) = delete;
  void write(int64_t utime, const Eigen::Isometry3d& T_world_cam);
  void flush();

 private:
  std::FILE* f_ = nullptr;
  std::string path_;
};

}  // namespace rgbdvo
