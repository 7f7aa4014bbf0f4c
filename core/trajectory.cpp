#include "core/trajectory.hpp"

#include "core/text.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace rgbdvo {

Trajectory readTumTrajectory(const std::string& path) {
  if (const std::string why = regularFileProblem(path); !why.empty()) throw std::runtime_error(path + ": " + why);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open for reading: " + std::strerror(errno));
  Trajectory out;
  std::string line;
  int lineno = 0;
  for (;;) {
    const LineRead lr = readLineBounded(in, line);
    if (lr == LineRead::kEof) break;
    ++lineno;
    if (lr == LineRead::kError) throw std::runtime_error(path + ":" + std::to_string(lineno) + ": read error");
    if (lr == LineRead::kTooLong)
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": line longer than " +
                               std::to_string(kMaxInputLineBytes) + " bytes, expected 'timestamp tx ty tz qx qy qz qw'");
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream is(line);
    double v[8];
    int n = 0;
    while (n < 8 && is >> v[n]) ++n;
    std::string rest;
    bool finite = true;
    for (int i = 0; i < n; ++i) finite = finite && std::isfinite(v[i]);
    if (n != 8 || !finite || (is >> rest && rest[0] != '#'))
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected 'timestamp tx ty tz qx qy qz qw'");
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) <= 0.01))
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": quaternion norm " + std::to_string(norm) + ", expected 1");
    q.normalize();
    StampedPose p;
    p.t_s = v[0];
    p.T_world_cam.setIdentity();
    p.T_world_cam.linear() = q.toRotationMatrix();
    p.T_world_cam.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    out.push_back(p);
  }
  if (in.bad()) throw std::runtime_error(path + ": read error after line " + std::to_string(lineno));
  return out;
}

std::string formatTumPose(double t_s, const Eigen::Isometry3d& T) {
  Eigen::Quaterniond q(T.rotation());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  const Eigen::Vector3d t = T.translation();
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.6f %.9g %.9g %.9g %.9g %.9g %.9g %.9g", t_s, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  return buf;
}

void writeTumTrajectory(const std::string& path, const Trajectory& traj) {
  CheckedLineWriter out(path, "trajectory");
  out.writeLine("# timestamp tx ty tz qx qy qz qw (camera to world)");
  for (const auto& p : traj) out.writeLine(formatTumPose(p.t_s, p.T_world_cam));
  out.close();
}

TumTrajectoryWriter::TumTrajectoryWriter(const std::string& path, const std::string& write_to)
    : out_(path, "trajectory", write_to) {
  out_.writeLine("# timestamp tx ty tz qx qy qz qw (camera to world)");
}

void TumTrajectoryWriter::write(int64_t utime, const Eigen::Isometry3d& T) {
  out_.writeLine(formatTumPose(static_cast<double>(utime) * 1e-6, T));
  ++poses_;
}

}  // namespace rgbdvo
