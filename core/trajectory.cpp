#include "core/trajectory.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

Trajectory readTumTrajectory(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": no such file or not readable");
  Trajectory out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream is(line);
    double v[8];
    int n = 0;
    while (n < 8 && is >> v[n]) ++n;
    std::string rest;
    if (n != 8 || (is >> rest && rest[0] != '#'))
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
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "# timestamp tx ty tz qx qy qz qw (camera to world)\n";
  for (const auto& p : traj) out << formatTumPose(p.t_s, p.T_world_cam) << "\n";
  if (!out) throw std::runtime_error(path + ": write failed");
}

TumTrajectoryWriter::TumTrajectoryWriter(const std::string& path) : path_(path) {
  f_ = std::fopen(path.c_str(), "w");
  if (!f_) throw std::runtime_error(path + ": cannot open for writing");
  std::fputs("# timestamp tx ty tz qx qy qz qw (camera to world)\n", f_);
}

TumTrajectoryWriter::~TumTrajectoryWriter() {
  if (f_) std::fclose(f_);
}

void TumTrajectoryWriter::write(int64_t utime, const Eigen::Isometry3d& T) {
  const std::string s = formatTumPose(static_cast<double>(utime) * 1e-6, T);
  std::fputs(s.c_str(), f_);
  std::fputc('\n', f_);
  std::fflush(f_);
}

void TumTrajectoryWriter::flush() { std::fflush(f_); }

}  // namespace rgbdvo
