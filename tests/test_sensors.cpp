// Sensor presets and other datasets' TUM-style layouts: every sensor preset renders a folder
// (`rgbdvo synth --camera P`) that `rgbdvo run --camera P` replays; ICL-NUIM's negative fy and
// ETH3D's calibration.txt / associated.txt folders replay.
#include "config/config.hpp"
#include "core/camera.hpp"
#include "core/metrics.hpp"
#include "core/trajectory.hpp"
#include "drivers/frame_source.hpp"
#include "drivers/synth_sequence.hpp"
#include "drivers/tum_source.hpp"
#include "test_support.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kSensorPresets = {"kinect_v1", "xtion", "astra", "d435", "d455", "azure_kinect"};

void writeText(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

/// Runs `rgbdvo run` on a folder; returns its exit status and leaves the trajectory in `traj`.
int runVo(const fs::path& dir, const std::string& extra, const fs::path& traj, const fs::path& log) {
  const std::string cmd = test::binPath("rgbdvo") + " run --source tum:" + dir.string() + " " + extra + " --trajectory " +
                          traj.string() + " > " + log.string() + " 2>&1";
  return WEXITSTATUS(std::system(cmd.c_str()));
}

AteResult ateOf(const fs::path& dir, const fs::path& traj) {
  return computeAte(readTumTrajectory((dir / "groundtruth.txt").string()), readTumTrajectory(traj.string()));
}

/// Median raw value of the valid pixels of the first depth image listed in depth.txt.
double medianRawDepth(const fs::path& dir) {
  std::ifstream in(dir / "depth.txt");
  std::string line;
  while (std::getline(in, line) && (line.empty() || line[0] == '#')) {
  }
  std::istringstream ls(line);
  std::string stamp, rel;
  ls >> stamp >> rel;
  const cv::Mat d = cv::imread((dir / rel).string(), cv::IMREAD_UNCHANGED);
  REQUIRE(d.type() == CV_16UC1);
  std::vector<uint16_t> v;
  for (int r = 0; r < d.rows; ++r)
    for (int c = 0; c < d.cols; ++c)
      if (d.at<uint16_t>(r, c)) v.push_back(d.at<uint16_t>(r, c));
  REQUIRE(!v.empty());
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

TEST_CASE("sensor presets: nominal 640x480 pinholes with millimetre depth, listed and valid") {
  const auto names = CameraIntrinsics::presetNames();
  for (const auto& p : kSensorPresets) {
    INFO(p);
    CHECK(std::find(names.begin(), names.end(), p) != names.end());
    const CameraIntrinsics c = CameraIntrinsics::preset(p);
    CHECK(c.validate().empty());
    CHECK(c.width == 640);
    CHECK(c.height == 480);
    CHECK(c.depth_scale == 1000.0);
    CHECK(c.fx == c.fy);
    CHECK(c.cx == 319.5);
    CHECK(c.cy == 239.5);
    CHECK_FALSE(c.hasDistortion());
  }
  // Distinct focal lengths: a preset is not an alias of another.
  std::vector<double> fx;
  for (const auto& p : kSensorPresets) fx.push_back(CameraIntrinsics::preset(p).fx);
  std::sort(fx.begin(), fx.end());
  CHECK(std::adjacent_find(fx.begin(), fx.end()) == fx.end());
  CHECK(CameraIntrinsics::preset("d455").rolling_shutter_ms == 0.0);  // global-shutter colour camera
  CHECK(CameraIntrinsics::preset("d435").rolling_shutter_ms > 0.0);
  // The existing presets are unchanged (TUM's 5000 units per metre).
  CHECK(CameraIntrinsics::preset("ros_default").depth_scale == 5000.0);
  CHECK(CameraIntrinsics::preset("tum_fr1").fx == 517.3);
  try {
    CameraIntrinsics::preset("realsense");
    FAIL("unknown preset accepted");
  } catch (const std::invalid_argument& e) {
    CHECK_THAT(e.what(), Catch::Contains("azure_kinect") && Catch::Contains("d435") && Catch::Contains("'realsense'"));
  }
}

TEST_CASE("sensor presets: a folder rendered with each preset replays with rgbdvo run --camera PRESET") {
  const fs::path root = test::tempDir("sensor_presets");
  for (const auto& p : kSensorPresets) {
    INFO("preset " << p);
    const fs::path dir = root / p;
    const std::string synth = test::binPath("rgbdvo") + " synth --scenario textured --frames 10 --quiet --camera " + p +
                              " --out " + dir.string() + " > " + (root / (p + ".synth.log")).string() + " 2>&1";
    REQUIRE(std::system(synth.c_str()) == 0);
    const CameraIntrinsics want = CameraIntrinsics::preset(p);
    const CameraIntrinsics got = loadCameraFile((dir / "camera.yaml").string());
    CHECK(got.fx == want.fx);
    CHECK(got.depth_scale == want.depth_scale);
    // The depth PNGs are in the preset's units: a desk corner 0.7-1.7 m away in millimetres.
    const double raw = medianRawDepth(dir);
    CHECK(raw / want.depth_scale > 0.5);
    CHECK(raw / want.depth_scale < 2.5);
    const fs::path traj = root / (p + ".txt");
    REQUIRE(runVo(dir, "--camera " + p, traj, root / (p + ".run.log")) == 0);
    const AteResult ate = ateOf(dir, traj);
    INFO(readText(root / (p + ".run.log")));
    CHECK(ate.matched == 10);
    CHECK(ate.rmse_m < 0.005);
  }
  // The depth scale matters: the D435 folder read at 500 units per metre doubles every depth and
  // translation. (At TUM's 5000 the desk would be 0.14-0.34 m away, nearer than the VO's minimum
  // depth, and no frame would track.)
  const fs::path dir = root / "d435";
  writeText(root / "d435_at_500.yaml", "camera:\n  preset: d435\n  depth_scale: 500\n");
  const fs::path wrong = root / "d435_at_500.txt";
  REQUIRE(runVo(dir, "--camera " + (root / "d435_at_500.yaml").string(), wrong, root / "wrong.log") == 0);
  const AteResult right = ateOf(dir, root / "d435.txt"), bad = ateOf(dir, wrong);
  CHECK(bad.rmse_m > 4 * right.rmse_m);
  fs::remove_all(root);
}
