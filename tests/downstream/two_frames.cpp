// Downstream use of rgbdvo::core: the odometry on the first two frames of a TUM folder
// (associations.txt), printing the motion and, when the folder has groundtruth.txt, its error.
// Exit 0 when the motion was estimated (and is within 1 cm / 0.5 deg of the ground truth).
#include <rgbdvo/core/odometry.hpp>
#include <rgbdvo/core/trajectory.hpp>
#include <rgbdvo/version.hpp>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: two_frames TUM_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  std::ifstream assoc(dir + "/associations.txt");
  std::vector<rgbdvo::Frame> frames;
  std::string line;
  while (frames.size() < 2 && std::getline(assoc, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    double t_rgb = 0, t_depth = 0;
    std::string rgb, depth;
    if (!(is >> t_rgb >> rgb >> t_depth >> depth)) continue;
    rgbdvo::Frame f;
    f.seq = frames.size();
    f.utime = static_cast<int64_t>(std::llround(t_rgb * 1e6));
    f.rgb = cv::imread(dir + "/" + rgb, cv::IMREAD_COLOR);
    f.depth = cv::imread(dir + "/" + depth, cv::IMREAD_ANYDEPTH);
    if (f.rgb.empty() || f.depth.empty()) {
      std::fprintf(stderr, "two_frames: cannot read %s / %s in %s\n", rgb.c_str(), depth.c_str(), dir.c_str());
      return 1;
    }
    frames.push_back(f);
  }
  if (frames.size() < 2) {
    std::fprintf(stderr, "two_frames: %s/associations.txt: fewer than 2 frames\n", dir.c_str());
    return 1;
  }

  rgbdvo::Odometry vo(rgbdvo::CameraIntrinsics::preset("ros_default"), rgbdvo::VoParams{});
  vo.process(frames[0]);
  const rgbdvo::FrameResult r = vo.process(frames[1]);
  const Eigen::Vector3d t = r.T_ref_cur.translation();
  const double angle_deg = Eigen::AngleAxisd(r.T_ref_cur.rotation()).angle() * 180.0 / M_PI;
  std::printf("rgbdvo %s: status %s, %d survivors; motion t = [%.4f %.4f %.4f] m, rotation %.3f deg\n",
              rgbdvo::kVersion, rgbdvo::toString(r.status), r.n_loop2, t.x(), t.y(), t.z(), angle_deg);
  if (r.status != rgbdvo::VoStatus::kSuccess) return 1;

  std::ifstream gt_file(dir + "/groundtruth.txt");
  if (!gt_file) return 0;
  const rgbdvo::Trajectory gt = rgbdvo::readTumTrajectory(dir + "/groundtruth.txt");
  if (gt.size() < 2) return 0;
  const Eigen::Isometry3d T_gt = gt[0].T_world_cam.inverse() * gt[1].T_world_cam;
  const double dt_m = (T_gt.translation() - t).norm();
  const double dr_deg = Eigen::AngleAxisd(T_gt.rotation().transpose() * r.T_ref_cur.rotation()).angle() * 180.0 / M_PI;
  std::printf("ground truth t = [%.4f %.4f %.4f] m; error %.4f m, %.3f deg\n", T_gt.translation().x(),
              T_gt.translation().y(), T_gt.translation().z(), dt_m, dr_deg);
  return dt_m < 0.01 && dr_deg < 0.5 ? 0 : 1;
}
