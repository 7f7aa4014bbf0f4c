// The odometry on real frames warped by known motions, its failure policy, determinism, and
// the theta-independent cache (selectByResponse, DistanceTable) the tuner relies on.
#include "core/features.hpp"
#include "core/odometry.hpp"
#include "test_support.hpp"

#include <opencv2/imgcodecs.hpp>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

using namespace rgbdvo;

namespace {

// The first `n` associated frames of a TUM folder (read directly: the test must not depend on
// the replay driver it is not about).
std::vector<Frame> loadTum(const std::string& dir, int n) {
  std::ifstream in(dir + "/associations.txt");
  std::vector<Frame> out;
  std::string line;
  while (static_cast<int>(out.size()) < n && std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    double tr, td;
    std::string fr, fd;
    is >> tr >> fr >> td >> fd;
    Frame f;
    f.seq = out.size();
    f.utime = static_cast<int64_t>(std::llround(tr * 1e6));
    f.rgb = cv::imread(dir + "/" + fr, cv::IMREAD_COLOR);
    f.depth = cv::imread(dir + "/" + fd, cv::IMREAD_UNCHANGED);
    out.push_back(f);
  }
  return out;
}

// Renders `f` as seen from a camera moved by T_ref_cur (forward warp with a z-buffer, then
// one-pixel holes filled from their neighbours).
Frame warp(const Frame& f, const CameraIntrinsics& cam, const Eigen::Isometry3d& T_ref_cur) {
  const Eigen::Isometry3d T_cur_ref = T_ref_cur.inverse();
  Frame out;
  out.seq = f.seq + 1;
  out.utime = f.utime + 33333;
  out.rgb = cv::Mat::zeros(f.rgb.size(), CV_8UC3);
  out.depth = cv::Mat::zeros(f.depth.size(), CV_16UC1);
  for (int v = 0; v < f.depth.rows; ++v)
    for (int u = 0; u < f.depth.cols; ++u) {
      const uint16_t d = f.depth.at<uint16_t>(v, u);
      if (!d) continue;
      const Eigen::Vector3d p = T_cur_ref * cam.backproject(u, v, d / cam.depth_scale);
      if (p.z() <= 0.1) continue;
      const Eigen::Vector2d uv = cam.project(p);
      const int x = static_cast<int>(std::lround(uv.x())), y = static_cast<int>(std::lround(uv.y()));
      if (x < 0 || y < 0 || x >= f.depth.cols || y >= f.depth.rows) continue;
      const uint16_t nd = static_cast<uint16_t>(std::lround(p.z() * cam.depth_scale));
      uint16_t& cur = out.depth.at<uint16_t>(y, x);
      if (cur == 0 || nd < cur) {
        cur = nd;
        out.rgb.at<cv::Vec3b>(y, x) = f.rgb.at<cv::Vec3b>(v, u);
      }
    }
  cv::Mat depth = out.depth.clone(), rgb = out.rgb.clone();
  for (int v = 1; v + 1 < depth.rows; ++v)
    for (int u = 1; u + 1 < depth.cols; ++u) {
      if (depth.at<uint16_t>(v, u)) continue;
      for (int k = 0; k < 4; ++k) {
        const int du = (k == 0) - (k == 1), dv = (k == 2) - (k == 3);
        if (uint16_t d = depth.at<uint16_t>(v + dv, u + du)) {
          out.depth.at<uint16_t>(v, u) = d;
          out.rgb.at<cv::Vec3b>(v, u) = rgb.at<cv::Vec3b>(v + dv, u + du);
          break;
        }
      }
    }
  return out;
}

double angleDeg(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) {
  return Eigen::AngleAxisd(A.linear().transpose() * B.linear()).angle() * 180.0 / M_PI;
}

}  // namespace

TEST_CASE("Odometry recovers known motions of a real frame warped by them", "[odometry]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  const CameraIntrinsics cam = CameraIntrinsics::preset("ros_default");
  const Frame f0 = loadTum(dir, 1).at(0);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  int recovered = 0;
  const int trials = 25;
  for (int t = 0; t < trials; ++t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(2.0 * M_PI / 180 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.03;
    Odometry odo(cam, namedParams("op2"));
    REQUIRE(odo.process(f0).status == VoStatus::kFirstFrame);
    const FrameResult r = odo.process(warp(f0, cam, T));
    if (r.status == VoStatus::kSuccess && (r.T_ref_cur.translation() - T.translation()).norm() < 0.01 && angleDeg(r.T_ref_cur, T) < 0.5)
      ++recovered;
  }
  INFO("recovered " << recovered << " of " << trials);
  CHECK(recovered >= trials * 9 / 10);
}

TEST_CASE("Odometry gives the same trajectory bit for bit for the same input and seed", "[odometry]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  const auto frames = loadTum(dir, 12);
  const CameraIntrinsics cam = CameraIntrinsics::preset("ros_default");
  auto run = [&](uint64_t seed) {
    VoParams p = namedParams("manual");
    p.seed = seed;
    Odometry odo(cam, p);
    std::vector<Eigen::Matrix4d> poses;
    for (const auto& f : frames) poses.push_back(odo.process(f).T_world_cur.matrix());
    return poses;
  };
  const auto a = run(1), b = run(1), c = run(2);
  REQUIRE(a.size() == b.size());
  for (size_t i = 0; i < a.size(); ++i) CHECK(a[i] == b[i]);  // exact equality, not approximate
  bool differs = false;
  for (size_t i = 0; i < a.size(); ++i) differs = differs || !(a[i] == c[i]);
  CHECK(differs);  // the seed really reaches RANSAC
}

TEST_CASE("A frame that fails holds the pose and the next frame bridges it", "[odometry]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  auto frames = loadTum(dir, 4);
  const CameraIntrinsics cam = CameraIntrinsics::preset("ros_default");
  Frame blank = frames[2];
  blank.rgb = cv::Mat(blank.rgb.size(), CV_8UC3, cv::Scalar(128, 128, 128));  // no texture at all
  Odometry odo(cam, namedParams("op2"));
  REQUIRE(odo.process(frames[0]).status == VoStatus::kFirstFrame);
  const FrameResult r1 = odo.process(frames[1]);
  REQUIRE(r1.status == VoStatus::kSuccess);
  const FrameResult r2 = odo.process(blank);
  CHECK(r2.status == VoStatus::kInsufficientFeatures);
  CHECK_FALSE(r2.reason.empty());
  CHECK(r2.T_world_cur.matrix() == r1.T_world_cur.matrix());  // held
  const FrameResult r3 = odo.process(frames[3]);
  CHECK(r3.status == VoStatus::kSuccess);
  CHECK(r3.ref_seq == 1);  // matched against the last good frame

  SECTION("a bad frame is a status, not an exception") {
    Frame bad = frames[3];
    bad.seq = 10;
    bad.depth = cv::Mat::zeros(240, 320, CV_16UC1);
    FrameResult rb;
    REQUIRE_NOTHROW(rb = odo.process(bad));
    CHECK(rb.status == VoStatus::kBadFrame);
    CHECK_THAT(rb.reason, Catch::Contains("depth 320x240 does not match rgb 640x480"));
    bad.depth = cv::Mat::zeros(480, 640, CV_8UC1);
    CHECK(odo.process(bad).status == VoStatus::kBadFrame);
  }
}

TEST_CASE("Features selected by response from a low-threshold detection match a direct detection", "[features][cache]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  const auto frames = loadTum(dir, 3);
  const CameraIntrinsics cam = CameraIntrinsics::preset("ros_default");
  VoParams lo = namedParams("manual");
  lo.tau_a = 0.0005;
  for (double tau : {0.0008, 0.0013, 0.002, 0.004}) {
    VoParams hi = lo;
    hi.tau_a = tau;
    for (const auto& f : frames) {
      const FrameFeatures all = extractFeatures(f, cam, lo);
      const FrameFeatures direct = extractFeatures(f, cam, hi);
      const FrameFeatures sel = selectByResponse(all, tau);
      // AKAZE's non-maximum suppression compares candidates above the threshold only, so the
      // sets can differ in principle; we demand at least 99 % agreement, measured here.
      int same = 0;
      std::map<std::pair<float, float>, int> seen;
      for (const auto& k : sel.keypoints) seen[{k.pt.x, k.pt.y}]++;
      for (const auto& k : direct.keypoints)
        if (seen[{k.pt.x, k.pt.y}]-- > 0) ++same;
      INFO("tau " << tau << ": direct " << direct.size() << ", selected " << sel.size() << ", common " << same);
      CHECK(same >= 0.99 * direct.size());
      CHECK(std::abs(sel.size() - direct.size()) <= 0.01 * direct.size() + 1);
      CHECK(sel.n_detected == Approx(direct.n_detected).margin(0.01 * direct.n_detected + 1));
    }
  }
}

TEST_CASE("DistanceTable gives exactly the brute-force cross-checked matches on any subsets", "[features][cache]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  const auto frames = loadTum(dir, 2);
  const CameraIntrinsics cam = CameraIntrinsics::preset("ros_default");
  VoParams lo = namedParams("manual");
  lo.tau_a = 0.0005;
  const FrameFeatures a = extractFeatures(frames[0], cam, lo), b = extractFeatures(frames[1], cam, lo);
  for (int k : {1, 4, 16}) {
    const DistanceTable table(a, b, k);
    for (double ta : {0.0005, 0.001, 0.003})
      for (double tb : {0.0005, 0.0015, 0.004}) {
        const FrameFeatures sa = selectByResponse(a, ta), sb = selectByResponse(b, tb);
        const auto expect = crossCheckMatch(sa, sb, 120);
        const auto got = table.crossCheckMatch(sa, sb, 120);
        INFO("k " << k << " tau " << ta << "/" << tb << ": " << expect.size() << " matches");
        REQUIRE(got.size() == expect.size());
        REQUIRE(expect.size() > 20);
        for (size_t i = 0; i < got.size(); ++i) {
          CHECK(got[i].prev == expect[i].prev);
          CHECK(got[i].cur == expect[i].cur);
          CHECK(got[i].distance == expect[i].distance);
        }
      }
  }
}

TEST_CASE("Detecting at a lower floor and selecting by response keeps the trajectory", "[odometry][cache]") {
  RGBDVO_REQUIRE_DATA(dir, "tum_fr1_xyz");
  const auto frames = loadTum(dir, 15);
  const CameraIntrinsics cam = CameraIntrinsics::preset("ros_default");
  VoParams p = namedParams("op2");
  Odometry direct(cam, p);
  p.detect_floor_tau = 0.0003;
  Odometry floored(cam, p);
  double worst_t = 0;
  for (const auto& f : frames) {
    const FrameResult a = direct.process(f), b = floored.process(f);
    REQUIRE(floored.lastDetection());
    CHECK(floored.lastDetection()->n_detected >= b.n_detected);
    CHECK(floored.lastDetection()->tau_a == Approx(0.0003));
    worst_t = std::max(worst_t, (a.T_world_cur.translation() - b.T_world_cur.translation()).norm());
  }
  // Not bit-exact: in about a third of the frames AKAZE's non-maximum suppression keeps one
  // extra keypoint (of ~750) at the lower threshold, which shifts match indices and so the
  // RANSAC draws; the trajectory then moves by about what a different seed does (~2 mm here).
  INFO("largest position difference " << worst_t << " m");
  CHECK(worst_t < 5e-3);
}
