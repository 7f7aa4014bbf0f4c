// rgbdvo_fake_tool: helpers for the OpenNI2 checks (tests only).
//
//   rgbdvo_fake_tool oni-to-tum REC.oni OUTDIR [--fake-groundtruth | --scenario NAME [--seed S]]
//       Plays REC.oni through the openni2 source and writes the same frames as a TUM folder:
//       rgb/T.png (BGR as read), depth/T.png (the recording's raw unit), rgb.txt, depth.txt,
//       associations.txt, camera.yaml (the source's intrinsics and depth_scale) and, with
//       --fake-groundtruth, groundtruth.txt from the synthetic device's box-room trajectory, with
//       --scenario, from the synthetic bench's scenario the device served (RGBDVO_FAKE_SCENARIO).
//   rgbdvo_fake_tool ate GT.txt EST.txt
//       Prints "ate_rmse_m X matched N": translation RMSE after SE(3) Umeyama alignment,
//       poses associated by nearest timestamp within 20 ms (as evo / TUM's associate.py).
#include "core/trajectory.hpp"
#include "drivers/openni2/openni2_source.hpp"
#include "fake_scene.hpp"
#if __has_include("drivers/synth_scenario.hpp")
#include "drivers/synth_scenario.hpp"
#define RGBDVO_FAKE_TOOL_HAVE_SYNTH 1
#endif

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <iostream>
#include <string>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

std::string stamp(int64_t utime) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6f", utime / 1e6);
  return buf;
}

/// Ground truth of tick k of the synthetic device: its box room, or a bench scenario.
using GtFn = std::function<Eigen::Isometry3d(double tick)>;

int oniToTum(const std::string& oni, const std::string& out, const GtFn& gt_of_tick) {
  const bool fake_gt = static_cast<bool>(gt_of_tick);
  auto src = makeOpenni2Source(oni + "?speed=0", SourceOptions{});
  fs::create_directories(fs::path(out) / "rgb");
  fs::create_directories(fs::path(out) / "depth");
  std::ofstream rgb_txt(fs::path(out) / "rgb.txt"), depth_txt(fs::path(out) / "depth.txt"), assoc(fs::path(out) / "associations.txt");
  rgb_txt << "# color images\n# file: '" << oni << "'\n# timestamp filename\n";
  depth_txt << "# depth maps\n# file: '" << oni << "'\n# timestamp filename\n";
  Trajectory gt;
  int n = 0;
  for (;;) {
    SourceItem it = src->next();
    if (it.kind == SourceItem::Kind::kEnd) break;
    if (it.kind != SourceItem::Kind::kFrame) throw std::runtime_error(oni + ": " + it.error);
    const std::string t = stamp(it.frame.utime);
    if (!cv::imwrite((fs::path(out) / "rgb" / (t + ".png")).string(), it.frame.rgb) ||
        !cv::imwrite((fs::path(out) / "depth" / (t + ".png")).string(), it.frame.depth))
      throw std::runtime_error(out + ": cannot write frame " + t);
    rgb_txt << t << " rgb/" << t << ".png\n";
    depth_txt << t << " depth/" << t << ".png\n";
    assoc << t << " rgb/" << t << ".png " << t << " depth/" << t << ".png\n";
    if (fake_gt) {
      // The synthetic device stamps tick k with k * 1e6 / 30 us and renders its pose at k / 30 s.
      const double tick = std::round(it.frame.utime * 30.0 / 1e6);
      gt.push_back({it.frame.utime / 1e6, gt_of_tick(tick)});
    }
    ++n;
  }
  const CameraIntrinsics c = src->camera();
  std::ofstream cam(fs::path(out) / "camera.yaml");
  cam.precision(17);  // round-trips the doubles: the TUM replay gets the very same camera
  cam << "# intrinsics of " << src->describe() << "\nfx: " << c.fx << "\nfy: " << c.fy << "\ncx: " << c.cx << "\ncy: " << c.cy
      << "\nwidth: " << c.width << "\nheight: " << c.height << "\ndepth_scale: " << c.depth_scale << "\n";
  if (fake_gt) writeTumTrajectory((fs::path(out) / "groundtruth.txt").string(), gt);
  std::cout << "wrote " << n << " frames of " << oni << " to " << out << "\n";
  return n > 0 ? 0 : 1;
}

int ate(const std::string& gt_path, const std::string& est_path) {
  const Trajectory gt = readTumTrajectory(gt_path), est = readTumTrajectory(est_path);
  std::vector<Eigen::Vector3d> a, b;
  size_t j = 0;
  for (const auto& e : est) {
    while (j + 1 < gt.size() && std::abs(gt[j + 1].t_s - e.t_s) <= std::abs(gt[j].t_s - e.t_s)) ++j;
    if (!gt.empty() && std::abs(gt[j].t_s - e.t_s) <= 0.02) {
      a.push_back(e.T_world_cam.translation());
      b.push_back(gt[j].T_world_cam.translation());
    }
  }
  if (a.size() < 3) throw std::runtime_error(est_path + ": only " + std::to_string(a.size()) + " poses match " + gt_path + " within 20 ms");
  Eigen::Matrix3Xd A(3, a.size()), B(3, b.size());
  for (size_t i = 0; i < a.size(); ++i) A.col(static_cast<long>(i)) = a[i], B.col(static_cast<long>(i)) = b[i];
  const Eigen::Matrix4d T = Eigen::umeyama(A, B, false);
  double se = 0;
  for (size_t i = 0; i < a.size(); ++i) se += ((T.topLeftCorner<3, 3>() * a[i] + T.topRightCorner<3, 1>()) - b[i]).squaredNorm();
  std::printf("ate_rmse_m %.9f matched %zu\n", std::sqrt(se / a.size()), a.size());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string usage =
      "usage: rgbdvo_fake_tool oni-to-tum REC.oni OUTDIR [--fake-groundtruth | --scenario NAME [--seed S]] | ate GT.txt EST.txt";
  try {
    const std::vector<std::string> a(argv + 1, argv + argc);
    if (a.size() >= 3 && a[0] == "oni-to-tum") {
      GtFn gt;
      if (a.size() == 4 && a[3] == "--fake-groundtruth") {
        gt = [](double tick) { return fake::fakeTrajectory(tick / 30.0); };
      } else if ((a.size() == 5 || a.size() == 7) && a[3] == "--scenario" && (a.size() == 5 || a[5] == "--seed")) {
#ifdef RGBDVO_FAKE_TOOL_HAVE_SYNTH
        auto sc = std::make_shared<synth::Scenario>(a[4], a.size() == 7 ? std::stoull(a[6]) : 0);
        gt = [sc](double tick) { return sc->pose(synth::frameTime(static_cast<int>(tick))); };
#else
        throw std::runtime_error("--scenario: this build has no synthetic bench");
#endif
      } else if (a.size() != 3) {
        std::cerr << usage << "\n";
        return 2;
      }
      return oniToTum(a[1], a[2], gt);
    }
    if (a.size() == 3 && a[0] == "ate") return ate(a[1], a[2]);
    std::cerr << usage << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "rgbdvo_fake_tool: error: " << e.what() << "\n";
    return 1;
  }
}
