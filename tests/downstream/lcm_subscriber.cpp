// Downstream LCM subscriber: types generated with lcm-gen from the installed .lcm files (not
// rgbdvo's headers). Reads an LCM log written by `rgbdvo run --lcm file://LOG?mode=w`, decodes
// every rgbdvo.pose_t and rgbdvo.odometry_t, and checks the poses against the TUM trajectory of
// the same run: the trajectory is the camera optical frame (z forward, y down) in the first
// camera's frame; pose_t must be the body (x forward, y left, z up) in a z-up world, i.e.
// T_world_body = R * T_world_cam * R^T with R the optical-to-body rotation (the default
// T_body_camera). The log must start with one rgbdvo.info_t naming VERSION. Exit 0 when every
// pose matches and the counts agree.
#include "rgbdvo/info_t.hpp"
#include "rgbdvo/odometry_t.hpp"
#include "rgbdvo/pose_t.hpp"

#include <lcm/lcm-cpp.hpp>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

struct Counts {
  int n_pose = 0, n_odometry = 0, n_info = 0, unmatched = 0;
  bool info_first = false;
  std::string version, body_frames;
  double max_pos_err = 0, max_rot_err_deg = 0;
  std::map<int64_t, Eigen::Isometry3d> traj;  // utime -> T_world_cam
  Eigen::Matrix3d R_body_cam;
  void onInfo(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::info_t* m) {
    if (n_info++ == 0) info_first = n_pose == 0 && n_odometry == 0;
    version = m->version;
    body_frames = m->frames;
  }
  void onPose(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::pose_t* m) {
    ++n_pose;
    auto it = traj.find(m->utime);
    if (it == traj.end()) {
      ++unmatched;
      return;
    }
    Eigen::Isometry3d B = Eigen::Isometry3d::Identity();
    B.linear() = R_body_cam;
    const Eigen::Isometry3d expect = B * it->second * B.inverse();
    const Eigen::Vector3d pos(m->pos[0], m->pos[1], m->pos[2]);
    const Eigen::Quaterniond q(m->orientation[0], m->orientation[1], m->orientation[2], m->orientation[3]);
    max_pos_err = std::max(max_pos_err, (pos - expect.translation()).norm());
    const double a = Eigen::AngleAxisd(expect.rotation().transpose() * q.normalized().toRotationMatrix()).angle();
    max_rot_err_deg = std::max(max_rot_err_deg, a * 180.0 / M_PI);
  }
  void onOdometry(const lcm::ReceiveBuffer*, const std::string&, const rgbdvo::odometry_t*) { ++n_odometry; }
};

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: lcm_subscriber LOG.lcmlog TRAJECTORY.txt VERSION\n");
    return 2;
  }
  Counts c;
  // Columns of R: the camera's x (right), y (down), z (forward) axes in the body frame.
  c.R_body_cam << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  std::ifstream tf(argv[2]);
  std::string line;
  while (std::getline(tf, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    double t, x, y, z, qx, qy, qz, qw;
    if (!(is >> t >> x >> y >> z >> qx >> qy >> qz >> qw)) continue;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(x, y, z);
    c.traj[static_cast<int64_t>(std::llround(t * 1e6))] = T;
  }
  lcm::LCM lc(std::string("file://") + argv[1] + "?mode=r&speed=0");
  if (!lc.good()) {
    std::fprintf(stderr, "lcm_subscriber: cannot read %s\n", argv[1]);
    return 1;
  }
  lc.subscribe("RGBDVO_POSE", &Counts::onPose, &c);
  lc.subscribe("RGBDVO_ODOMETRY", &Counts::onOdometry, &c);
  lc.subscribe("RGBDVO_INFO", &Counts::onInfo, &c);
  while (lc.handle() == 0) {
  }
  std::printf("lcm_subscriber: info_t %s (rgbdvo %s), %d pose_t, %d odometry_t, %zu trajectory lines; %d poses "
              "without a trajectory line; body pose vs R*T_world_cam*R^T: max %.2g m, %.2g deg\n",
              c.info_first ? "first" : "NOT first", c.version.c_str(), c.n_pose, c.n_odometry, c.traj.size(),
              c.unmatched, c.max_pos_err, c.max_rot_err_deg);
  const bool ok = c.n_info == 1 && c.info_first && c.version == argv[3] && c.n_pose > 0 && c.n_pose == c.n_odometry && c.n_pose == static_cast<int>(c.traj.size()) &&
                  c.unmatched == 0 && c.max_pos_err < 1e-5 && c.max_rot_err_deg < 1e-3;
  return ok ? 0 : 1;
}
