/// Stamped camera-to-world poses and the TUM trajectory text format
/// ("timestamp tx ty tz qx qy qz qw", seconds and metres, one pose per line, '#' comments).
#pragma once

#include "rgbdvo/core/text.hpp"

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
/// qy qz qw'" (or "PATH: no such file", "PATH: is a directory", "PATH: is not a regular file",
/// a line longer than kMaxInputLineBytes, a read error) on bad input. Only regular files are
/// read (a FIFO or /dev/zero would never end). Quaternions are normalised; a quaternion whose
/// norm is far from 1 (|n - 1| > 0.01) is an error.
Trajectory readTumTrajectory(const std::string& path);

/// One TUM line (no newline), 6 decimals for time, 9 significant for the rest.
std::string formatTumPose(double t_s, const Eigen::Isometry3d& T_world_cam);

/// Writes a whole trajectory. Throws std::runtime_error naming the path and errno when the file
/// cannot be written completely.
void writeTumTrajectory(const std::string& path, const Trajectory& traj);

/// Appends poses line by line and flushes each, so a run that stops early keeps what it wrote.
/// Every write is checked (CheckedLineWriter): a failed one (disk full, I/O error) throws
/// "trajectory 'PATH': write failed: No space left on device" and leaves the file holding
/// posesWritten() whole poses.
class TumTrajectoryWriter {
 public:
  /// `write_to`: see CheckedLineWriter.
  explicit TumTrajectoryWriter(const std::string& path, const std::string& write_to = "");  ///< throws naming the path and errno
  void write(int64_t utime, const Eigen::Isometry3d& T_world_cam);
  /// Throws when the file is not all on disk (a failed write earlier, or fflush fails now).
  void flush() { out_.flush(); }
  /// Flushes and closes, checking fclose too. Throws like flush(). Idempotent.
  void close() { out_.close(); }
  /// Poses whose line reached the file (flushed) so far.
  uint64_t posesWritten() const { return poses_; }
  const std::string& path() const { return out_.path(); }

 private:
  CheckedLineWriter out_;
  uint64_t poses_ = 0;
};

}  // namespace rgbdvo
