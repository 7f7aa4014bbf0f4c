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

TEST_CASE("ICL-NUIM camera: a negative fy is accepted and back-projects with camera y up") {
  const CameraIntrinsics icl = CameraIntrinsics::preset("icl_nuim");
  CHECK(icl.fx == 481.2);
  CHECK(icl.fy == -480.0);
  CHECK(icl.depth_scale == 5000.0);
  CHECK(icl.validate().empty());
  // A pixel above the principal point is a point with y > 0 (camera y up), and projecting it
  // gives the pixel back.
  const Eigen::Vector3d p = icl.backproject(319.5, 139.5, 2.0);
  CHECK(p.y() == Approx(100.0 * 2.0 / 480.0));
  CHECK((icl.project(p) - Eigen::Vector2d(319.5, 139.5)).norm() < 1e-9);
  CameraIntrinsics bad = icl;
  bad.fy = -0.5;
  CHECK_THAT(bad.validate(), Catch::Contains("camera.fy = -0.5") && Catch::Contains("|fy|"));
  bad = icl;
  bad.fx = -481.2;
  CHECK_THAT(bad.validate(), Catch::Contains("camera.fx = -481.2"));
  // The dataset's published numbers, as a user copies them into a camera file.
  const fs::path dir = test::tempDir("icl_camera");
  writeText(dir / "camera.yaml", "camera:\n  fx: 481.20\n  fy: -480.00\n  cx: 319.50\n  cy: 239.50\n");
  const CameraIntrinsics c = loadCameraFile((dir / "camera.yaml").string());
  CHECK(c.fy == -480.0);
  CHECK(c.depth_scale == 5000.0);
  fs::remove_all(dir);
}

TEST_CASE("ICL-NUIM camera: a folder rendered with fy < 0 replays, and reading fy as positive mirrors it") {
  const fs::path root = test::tempDir("icl_replay");
  const fs::path dir = root / "living_room_like";
  const std::string synth = test::binPath("rgbdvo") + " synth --scenario textured --frames 20 --quiet --camera icl_nuim --out " +
                            dir.string() + " > " + (root / "synth.log").string() + " 2>&1";
  REQUIRE(std::system(synth.c_str()) == 0);
  CHECK(loadCameraFile((dir / "camera.yaml").string()).fy == -480.0);
  REQUIRE(runVo(dir, "", root / "own.txt", root / "own.log") == 0);  // the folder's camera.yaml
  REQUIRE(runVo(dir, "--camera icl_nuim", root / "preset.txt", root / "preset.log") == 0);
  writeText(root / "positive.yaml", "camera:\n  preset: icl_nuim\n  fy: 480\n");
  REQUIRE(runVo(dir, "--camera " + (root / "positive.yaml").string(), root / "positive.txt", root / "positive.log") == 0);
  const AteResult own = ateOf(dir, root / "own.txt"), preset = ateOf(dir, root / "preset.txt"),
                  mirrored = ateOf(dir, root / "positive.txt");
  INFO(readText(root / "own.log"));
  CHECK(own.matched == 20);
  CHECK(own.rmse_m < 0.005);
  CHECK(preset.rmse_m == own.rmse_m);
  CHECK(mirrored.rmse_m > 4 * own.rmse_m);
  fs::remove_all(root);
}

TEST_CASE("ETH3D folder: associated.txt and calibration.txt with the size from the first image replay") {
  const fs::path root = test::tempDir("eth3d");
  const fs::path dir = root / "eth3d_like";
  synth::SequenceOptions o;
  o.frames = 10;
  // ETH3D's SLAM images are 739x458 (undistorted); a calibration of that size.
  o.camera.fx = o.camera.fy = 726.28741455078;
  o.camera.cx = 354.6496887207;
  o.camera.cy = 186.46566772461;
  o.camera.width = 739;
  o.camera.height = 458;
  synth::writeTumFolder(synth::Sequence("textured", o), dir.string());
  fs::remove(dir / "camera.yaml");
  fs::rename(dir / "associations.txt", dir / "associated.txt");
  writeText(dir / "calibration.txt", "726.28741455078 726.28741455078 354.6496887207 186.46566772461\n");

  const auto src = makeTumSource(dir.string(), SourceOptions{});
  const CameraIntrinsics c = src->camera();
  CHECK(c.fx == 726.28741455078);
  CHECK(c.cy == 186.46566772461);
  CHECK(c.width == 739);
  CHECK(c.height == 458);
  CHECK(c.depth_scale == 5000.0);
  CHECK(c.rolling_shutter_ms == 0.0);
  CHECK_THAT(src->describe(), Catch::Contains("from associated.txt") && Catch::Contains("calibration.txt (ETH3D, 739x458"));
  CHECK(src->frameCount() == 10);
  CHECK(src->next().kind == SourceItem::Kind::kFrame);

  REQUIRE(runVo(dir, "", root / "eth3d.txt", root / "eth3d.log") == 0);
  const AteResult ate = ateOf(dir, root / "eth3d.txt");
  INFO(readText(root / "eth3d.log"));
  CHECK(ate.matched == 10);
  CHECK(ate.rmse_m < 0.005);

  // A preset or camera file still wins over calibration.txt.
  SourceOptions preset;
  preset.camera_preset = "ros_default";
  CHECK(makeTumSource(dir.string(), preset)->camera().width == 640);

  // Bad calibration files: one line naming the file and what was expected.
  auto openError = [&]() -> std::string {
    try {
      makeTumSource(dir.string(), SourceOptions{});
    } catch (const SourceError& e) {
      return e.what();
    }
    return "";
  };
  writeText(dir / "calibration.txt", "726.3 726.3 354.6\n");
  CHECK_THAT(openError(), Catch::Contains("calibration.txt:1: expected one line 'fx fy cx cy'"));
  writeText(dir / "calibration.txt", "726.3 726.3 354.6 186.5\n1 2 3 4\n");
  CHECK_THAT(openError(), Catch::Contains("calibration.txt:2: expected one line 'fx fy cx cy'"));
  writeText(dir / "calibration.txt", "");
  CHECK_THAT(openError(), Catch::Contains("calibration.txt: empty"));
  writeText(dir / "calibration.txt", "726.3 726.3 900 186.5\n");
  CHECK_THAT(openError(), Catch::Contains("camera.cx = 900"));
  writeText(dir / "calibration.txt", "726.3 726.3 354.6 186.5\n");
  std::string first;
  {
    std::ifstream in(dir / "associated.txt");
    std::string t;
    in >> t >> first;
  }
  fs::remove(dir / first);
  CHECK_THAT(openError(), Catch::Contains("gives no image size") && Catch::Contains(first));
  fs::remove_all(root);
}
