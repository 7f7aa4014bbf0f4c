// Synthetic bench: geometry (a scene point lands where the renderer drew it, depth equals the
// analytic distance, occlusion), the depth noise model against its own prediction, dropouts,
// anti-aliasing, determinism per seed, keypoint counts against real TUM frames, the low-texture
// segment, the TUM writer round trip, the source, and the lead's odometry on the scenarios.
#include "config/config.hpp"
#include "core/metrics.hpp"
#include "core/odometry.hpp"
#include "drivers/synth_sequence.hpp"
#include "drivers/synth_source.hpp"
#include "drivers/tum_source.hpp"
#include "test_support.hpp"

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <sys/wait.h>

using namespace rgbdvo;
using namespace rgbdvo::synth;

namespace {

const CameraIntrinsics kCam = CameraIntrinsics::preset("ros_default");

// A 3 x 3 x 2.5 m room, walls flat grey (albedo 0.5), default lighting (radiance = albedo).
Scene greyRoom() {
  Scene s(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, 3, 2.5)});
  for (int id = 0; id < 6; ++id) {
    const Surface& f = s.surface(id);
    s.setTexture(id, cv::Mat(static_cast<int>(f.size_r / 0.01), static_cast<int>(f.size_s / 0.01), CV_8UC3, cv::Scalar(128, 128, 128)));
  }
  return s;
}

// A grey texture for surface `id` with black discs of radius 2 cm at the given (s, r), 2 mm
// texels. Texel i covers s in [i, i + 1) * 2 mm, while OpenCV's drawing coordinate i is the centre
// of pixel i: surface coordinate s is drawing coordinate s / texel - 0.5.
cv::Mat markerTexture(const Scene& s, int id, const std::vector<Eigen::Vector2d>& centres_sr, const cv::Scalar& bg = cv::Scalar(128, 128, 128)) {
  const Surface& f = s.surface(id);
  const double texel = 0.002;
  cv::Mat t(static_cast<int>(std::lround(f.size_r / texel)), static_cast<int>(std::lround(f.size_s / texel)), CV_8UC3, bg);
  for (const auto& c : centres_sr)
    cv::circle(t, cv::Point(static_cast<int>(std::lround((c.x() / texel - 0.5) * 16)), static_cast<int>(std::lround((c.y() / texel - 0.5) * 16))), static_cast<int>(0.02 / texel * 16), cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA, 4);
  return t;
}

Eigen::Isometry3d pose(const Eigen::Vector3d& p, double yaw_deg, double pitch_deg, double roll_deg) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = lookRotation(yaw_deg * M_PI / 180, pitch_deg * M_PI / 180, roll_deg * M_PI / 180);
  T.translation() = p;
  return T;
}

// Darkness-weighted centroid (weight = bg - value, clipped at 0) of a grey channel in a window.
Eigen::Vector2d darkCentroid(const cv::Mat& radiance, const cv::Rect& win, float bg) {
  double sw = 0, su = 0, sv = 0;
  for (int v = win.y; v < win.y + win.height; ++v)
    for (int u = win.x; u < win.x + win.width; ++u) {
      const float w = std::max(0.0f, bg - radiance.at<cv::Vec3f>(v, u)[1]);
      sw += w, su += w * u, sv += w * v;
    }
  REQUIRE(sw > 0);
  return {su / sw, sv / sw};
}

int akazeCount(const cv::Mat& bgr, double threshold) {
  cv::Ptr<cv::AKAZE> ak = cv::AKAZE::create();
  ak->setThreshold(threshold);
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  std::vector<cv::KeyPoint> kp;
  ak->detect(g, kp);
  return static_cast<int>(kp.size());
}

bool sameMat(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && std::equal(a.datastart, a.dataend, b.datastart);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

TEST_CASE("A scene point projects where the renderer drew it, with the depth of its plane", "[synth]") {
  Scene scene = greyRoom();
  // Markers on the east wall (x = 3, surface 1, (s, r) = (y, z)) and on the front face of a box
  // standing in front of it (box 0, face at x = 2.2, surface 6 + 0).
  // (1.15, 0.5) is hidden behind the box from every pose below.
  const std::vector<Eigen::Vector2d> wall_sr{{1.1, 1.3}, {1.9, 0.9}, {1.6, 1.6}, {2.3, 1.2}, {1.15, 0.5}};
  scene.setTexture(1, markerTexture(scene, 1, wall_sr));
  const int box = scene.addBox({Eigen::Vector3d(2.2, 0.9, 0.0), Eigen::Vector3d(2.5, 1.4, 1.0)});
  const int box_face = 6 * (box + 1) + 0;
  const Eigen::Vector2d box_sr(0.25, 0.6);  // (s, r) = (y - 0.9, z) on the box face
  scene.setTexture(box_face, markerTexture(scene, box_face, {box_sr}));

  const RayTable rays(kCam);
  RenderOptions ro;
  ro.threads = 2;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jit(-1, 1);
  int checked = 0, occluded = 0;
  for (int k = 0; k < 6; ++k) {
    const Eigen::Isometry3d T = pose(Eigen::Vector3d(0.8 + 0.1 * jit(rng), 1.4 + 0.05 * jit(rng), 1.1 + 0.05 * jit(rng)), 8 * jit(rng), 6 * jit(rng), 12 * jit(rng));
    RenderedView v;
    renderView(scene, rays, T, ro, v);
    std::vector<std::pair<int, Eigen::Vector2d>> markers;
    for (const auto& sr : wall_sr) markers.push_back({1, sr});
    markers.push_back({box_face, box_sr});
    for (const auto& [id, sr] : markers) {
      const Eigen::Vector3d P = scene.surfacePoint(id, sr.x(), sr.y());
      const Eigen::Vector3d Pc = T.inverse() * P;
      REQUIRE(Pc.z() > 0);
      const Eigen::Vector2d uv = kCam.project(Pc);
      if (uv.x() < 30 || uv.y() < 30 || uv.x() > kCam.width - 31 || uv.y() > kCam.height - 31) continue;
      const int u = static_cast<int>(std::lround(uv.x())), vv = static_cast<int>(std::lround(uv.y()));
      // Visible markers: the pixel sees the marker's surface, the drawn disc's centroid is at
      // the projection, and the depth is that of the plane along the pixel's ray.
      const int seen = v.surface.at<uint16_t>(vv, u) - 1;
      const Eigen::Vector3d d = T.linear() * rays.ray(u, vv);
      const Surface& f = scene.surface(seen);
      const double z_plane = (f.plane - T.translation()[f.axis]) / d[f.axis];
      CHECK(std::abs(v.depth_m.at<float>(vv, u) - z_plane) < 1e-5);
      if (seen != id) {
        // Occluded: only the east-wall marker hidden by the box may be, and then the box is in front.
        CHECK(id == 1);
        CHECK(seen / 6 == box + 1);
        CHECK(z_plane < Pc.z());
        ++occluded;
        continue;
      }
      CHECK(std::abs(z_plane - Pc.z()) < 0.03);  // the disc's centre pixel is on the disc's plane, near P
      const Eigen::Vector2d c = darkCentroid(v.radiance, cv::Rect(u - 25, vv - 25, 51, 51), 128.0f / 255.0f);
      INFO("pose " << k << " surface " << id << " projection " << uv.transpose() << " drawn " << c.transpose());
      CHECK((c - uv).norm() < 0.05);
      ++checked;
    }
  }
  CHECK(checked >= 18);
  CHECK(occluded >= 3);
}

TEST_CASE("Depth of a known plane equals the analytic distance within the noise model", "[synth]") {
  const Scene scene = greyRoom();
  const RayTable rays(kCam);
  // The east wall (x = 3) seen obliquely (yaw 55 deg) from 1 m: depth about 0.95 .. 2.8 m across it.
  const Eigen::Isometry3d T = pose(Eigen::Vector3d(2.0, 0.3, 1.2), 55, 0, 0);
  RenderedView v;
  renderView(scene, rays, T, RenderOptions{}, v);
  const DepthModel model;
  const cv::Mat raw = simulateDepth(v, kCam, model, 11, 0);
  // Stride 8 px: the correlated part of the noise (Gaussian, sigma 2 px) has decayed to 2 % there.
  std::vector<double> e_near, e_far, e_all;
  int valid = 0, total = 0;
  for (int y = 20; y < kCam.height - 20; y += 8)
    for (int x = 20; x < kCam.width - 20; x += 8) {
      if (v.surface.at<uint16_t>(y, x) != 2) continue;  // east wall only
      const Eigen::Vector3d d = T.linear() * rays.ray(x, y);
      const double z = (3.0 - T.translation().x()) / d.x();  // analytic, independent of the renderer
      if (z < model.min_m || z > model.max_m) continue;
      ++total;
      const uint16_t r = raw.at<uint16_t>(y, x);
      if (r == 0) continue;
      ++valid;
      const double e = (r / kCam.depth_scale - z) / model.sigma(z, kCam.fx);
      e_all.push_back(e);
      (z < 1.6 ? e_near : e_far).push_back(e);
    }
  REQUIRE(total > 1500);
  REQUIRE(e_near.size() > 500);
  REQUIRE(e_far.size() > 500);
  CHECK(valid > 0.97 * total);  // a plain wall: only the random speckle dropouts
  auto meanStd = [](const std::vector<double>& e) {
    double m = 0, s = 0;
    for (double x : e) m += x / e.size();
    for (double x : e) s += (x - m) * (x - m) / (e.size() - 1);
    return std::pair<double, double>(m, std::sqrt(s));
  };
  const auto [m, s] = meanStd(e_all);
  const auto [mn, sn] = meanStd(e_near);
  const auto [mf, sf] = meanStd(e_far);
  INFO("normalised error: all n=" << e_all.size() << " mean " << m << " std " << s << "; near n=" << e_near.size() << " std " << sn << "; far n=" << e_far.size() << " std " << sf);
  CHECK(std::abs(m) < 3.0 / std::sqrt(static_cast<double>(e_all.size())));
  CHECK(s > 0.9);
  CHECK(s < 1.1);
  // sigma grows with z^2: both the near and the far half match the model separately.
  CHECK(sn > 0.85);
  CHECK(sn < 1.15);
  CHECK(sf > 0.85);
  CHECK(sf < 1.15);
  CHECK(model.sigma(3.0, kCam.fx) / model.sigma(1.0, kCam.fx) == Approx(9.0).epsilon(0.01));
  CHECK(model.sigma(2.0, kCam.fx) == Approx(1.5e-3 * 4).epsilon(0.01));
}

TEST_CASE("Depth has no return out of range, on grazing surfaces and in projector shadows", "[synth]") {
  const RayTable rays(kCam);
  const DepthModel model;
  {
    // An 8 m long room: the far wall is beyond 4.5 m; the floor far ahead is grazing.
    const Scene scene(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(8, 3, 2.5)});
    RenderedView v;
    renderView(scene, rays, pose(Eigen::Vector3d(0.6, 1.5, 1.2), 0, -8, 0), RenderOptions{}, v);
    const cv::Mat raw = simulateDepth(v, kCam, model, 3, 0);
    int far = 0, grazing = 0, bad = 0;
    for (int y = 0; y < kCam.height; ++y)
      for (int x = 0; x < kCam.width; ++x) {
        const float z = v.depth_m.at<float>(y, x);
        const bool out = z > model.max_m || z < model.min_m, graze = v.cos_inc.at<float>(y, x) < model.grazing_cos_drop;
        far += out;
        grazing += graze;
        bad += (out || graze) && raw.at<uint16_t>(y, x) != 0;
      }
    CHECK(far > 10000);
    CHECK(grazing > 100);
    CHECK(bad == 0);
  }
  // A box 1.4 m in front of a wall 3.4 m away: the projector (at +X) leaves a band without
  // return left of the box's left edge, as wide as the disparity difference.
  Scene scene(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(4, 3, 2.5)});
  scene.addBox({Eigen::Vector3d(2.0, 1.2, 0.0), Eigen::Vector3d(2.3, 1.6, 1.6)});
  RenderedView v;
  renderView(scene, rays, pose(Eigen::Vector3d(0.6, 1.5, 1.2), 0, -8, 0), RenderOptions{}, v);
  const cv::Mat raw = simulateDepth(v, kCam, model, 3, 0);
  const double bf = model.baseline_m * kCam.fx;
  int shadow_rows = 0;
  for (int y = 100; y < 300; y += 10) {
    for (int x = 1; x < kCam.width; ++x) {
      const float zf = v.depth_m.at<float>(y, x), zb = v.depth_m.at<float>(y, x - 1);
      if (v.surface.at<uint16_t>(y, x) > 6 && v.surface.at<uint16_t>(y, x - 1) <= 6 && zb > zf + 0.5) {
        const int w = static_cast<int>(std::floor(bf * (1.0 / zf - 1.0 / zb)));
        REQUIRE(w >= 10);
        for (int k = 1; k <= w; ++k) CHECK(raw.at<uint16_t>(y, x - k) == 0);
        // left of the shadow the wall has returns again (all but rare speckle dropouts)
        int back = 0;
        for (int k = w + 3; k <= w + 12; ++k) back += raw.at<uint16_t>(y, x - k) > 0;
        CHECK(back >= 9);
        ++shadow_rows;
        break;
      }
    }
  }
  CHECK(shadow_rows == 20);
  // The model switched off: exact depth in range.
  DepthModel exact;
  exact.enabled = false;
  const cv::Mat ex = simulateDepth(v, kCam, exact, 3, 0);
  CHECK(ex.at<uint16_t>(240, 320) == static_cast<uint16_t>(std::lround(v.depth_m.at<float>(240, 320) * kCam.depth_scale)));
}

TEST_CASE("Silhouette edges are anti-aliased", "[synth]") {
  Scene scene(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, 3, 2.5)});
  for (int id = 0; id < 6; ++id) scene.setTexture(id, cv::Mat(10, 10, CV_8UC3, cv::Scalar(255, 255, 255)));
  const int box = scene.addBox({Eigen::Vector3d(2.0, 1.0, 0.0), Eigen::Vector3d(2.3, 1.5, 1.8)});
  for (int f = 0; f < 6; ++f) scene.setTexture(6 * (box + 1) + f, cv::Mat(4, 4, CV_8UC3, cv::Scalar(0, 0, 0)));
  const RayTable rays(kCam);
  const Eigen::Isometry3d T = pose(Eigen::Vector3d(0.7, 1.3, 1.0), 3, 0, 7);  // rolled: slanted edges
  auto midTones = [&](int grid) {
    RenderOptions ro;
    ro.aa_grid = grid;
    RenderedView v;
    renderView(scene, rays, T, ro, v);
    int n = 0;
    for (int y = 0; y < kCam.height; ++y)
      for (int x = 0; x < kCam.width; ++x) {
        const float g = v.radiance.at<cv::Vec3f>(y, x)[1];
        n += g > 0.15f && g < 0.85f;
      }
    return n;
  };
  const int aa = midTones(2), none = midTones(1);
  INFO("pixels between black and white: anti-aliased " << aa << ", without " << none);
  CHECK(none == 0);
  CHECK(aa > 300);
}

TEST_CASE("One seed gives byte-identical frames, another seed differs, threads do not matter", "[synth]") {
  SequenceOptions o;
  o.frames = 20;
  o.seed = 7;
  o.threads = 2;
  const Sequence a("textured", o), b("textured", o);
  o.threads = 1;
  const Sequence c("textured", o);
  o.seed = 8;
  o.threads = 2;
  const Sequence d("textured", o);
  for (int i : {0, 13}) {
    const Frame fa = a.frame(i), fb = b.frame(i), fc = c.frame(i), fd = d.frame(i);
    CHECK(sameMat(fa.rgb, fb.rgb));
    CHECK(sameMat(fa.depth, fb.depth));
    CHECK(sameMat(fa.rgb, fc.rgb));
    CHECK(sameMat(fa.depth, fc.depth));
    cv::Mat diff;
    cv::absdiff(fa.rgb, fd.rgb, diff);
    CHECK(cv::countNonZero(diff.reshape(1)) > 0.5 * diff.total() * 3);
    CHECK_FALSE(sameMat(fa.depth, fd.depth));
    CHECK(fa.utime == frameUtime(i));
    CHECK(fa.seq == static_cast<uint64_t>(i));
  }
  // The ground truth differs with the seed too (motion phases), and is exact by construction.
  CHECK((a.pose(10).translation() - d.pose(10).translation()).norm() > 1e-3);
  const Trajectory gt = synthGroundTruth("textured", 20, 7);
  REQUIRE(gt.size() == 20);
  for (int i = 0; i < 20; ++i) {
    CHECK(gt[i].t_s == Approx(frameUtime(i) * 1e-6).margin(1e-9));
    CHECK((gt[i].T_world_cam.matrix() - a.pose(i).matrix()).norm() < 1e-12);
  }
}

TEST_CASE("AKAZE finds as many keypoints on textured frames as on real TUM frames", "[synth]") {
  const Sequence seq("textured");
  std::vector<double> c13, c20;
  for (int i = 0; i < seq.size(); i += 50) {
    const Frame f = seq.frame(i);
    c13.push_back(akazeCount(f.rgb, 0.0013));
    c20.push_back(akazeCount(f.rgb, 0.002));
    std::cout << "synth:textured frame " << i << ": AKAZE 0.0013: " << c13.back() << ", 0.002: " << c20.back() << "\n";
  }
  for (double c : c13) {
    CHECK(c >= 500);
    CHECK(c <= 1500);
  }
  for (double c : c20) CHECK(c >= 350);

  const std::string tum = rgbdvo::test::dataPath("tum_fr1_xyz");
  if (tum.empty()) {
    WARN("skipped the comparison with real frames: tum_fr1_xyz not found under " << rgbdvo::test::dataRoot());
    return;
  }
  std::ifstream in(tum + "/rgb.txt");
  std::string line;
  std::vector<double> r13;
  int k = 0;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#' && k++ % 10 == 0) {
      std::istringstream is(line);
      double t;
      std::string file;
      is >> t >> file;
      r13.push_back(akazeCount(cv::imread(tum + "/" + file), 0.0013));
    }
  REQUIRE(r13.size() >= 10);
  const double ratio = median(c13) / median(r13);
  std::cout << "AKAZE 0.0013 median: synth:textured " << median(c13) << ", real tum_fr1_xyz " << median(r13) << " (ratio " << ratio << ")\n";
  CHECK(ratio > 0.6);
  CHECK(ratio < 1.6);
}

TEST_CASE("low-texture: the designated segment faces bare walls and has few keypoints", "[synth]") {
  const FrameRange hard = synthHardSegment("low-texture");
  REQUIRE(hard.begin == 100);
  REQUIRE(hard.end == 160);
  for (uint64_t seed : {0u, 5u}) {
    SequenceOptions o;
    o.seed = seed;
    const Sequence seq("low-texture", o);
    // Frames 102-156 see nothing but the bare wall and its two fittings; at the ends of the
    // segment a sliver of the corner posters is still (or already) in view.
    for (int i = hard.begin; i < hard.end; i += 2) {
      const double tf = seq.texturedFraction(i);
      INFO("seed " << seed << " frame " << i << ": textured view " << tf);
      if (i >= 102 && i <= 156) CHECK(tf == 0.0);
      CHECK(tf < 0.1);
      if (i >= 102 && i <= 156 && i % 6 == 0) CHECK(akazeCount(seq.frame(i).rgb, 0.0013) <= 60);
    }
    for (int i : {0, 40, 80, 99, 160, 200, 250, 299}) {
      const int n = akazeCount(seq.frame(i).rgb, 0.0013);
      INFO("seed " << seed << " frame " << i << ": " << n << " keypoints");
      CHECK(n >= 200);
    }
  }
  CHECK(synthHardSegment("textured").empty());
  CHECK(synthHardSegment("fast-rotation").size() == 60);
  CHECK(synthHardSegment("lighting").size() == 100);
}

TEST_CASE("Trajectories move at TUM-like speeds and the robot's is planar", "[synth]") {
  auto speeds = [](const Trajectory& gt) {
    double v = 0, w = 0;
    for (size_t i = 1; i < gt.size(); ++i) {
      const Eigen::Isometry3d d = gt[i - 1].T_world_cam.inverse() * gt[i].T_world_cam;
      const double dt = gt[i].t_s - gt[i - 1].t_s;
      v += d.translation().norm() / dt / (gt.size() - 1);
      w += Eigen::AngleAxisd(d.rotation()).angle() * 180 / M_PI / dt / (gt.size() - 1);
    }
    return std::pair<double, double>(v, w);
  };
  for (const char* name : {"textured", "lighting", "robot"}) {
    for (uint64_t seed : {0u, 1u}) {
      const auto [v, w] = speeds(synthGroundTruth(name, 300, seed));
      INFO(name << " seed " << seed << ": mean " << v << " m/s, " << w << " deg/s");
      CHECK(v > 0.15);
      CHECK(v < 0.4);
      CHECK(w > 8);
      CHECK(w < 40);
    }
  }
  // fast-rotation: the segment turns several times faster than the rest.
  const Trajectory fr = synthGroundTruth("fast-rotation", 300, 0);
  double peak_in = 0, peak_out = 0;
  for (size_t i = 1; i < fr.size(); ++i) {
    const double w = Eigen::AngleAxisd((fr[i - 1].T_world_cam.inverse() * fr[i].T_world_cam).rotation()).angle() * 180 / M_PI * 30;
    (i >= 100 && i < 160 ? peak_in : peak_out) = std::max(i >= 100 && i < 160 ? peak_in : peak_out, w);
  }
  CHECK(peak_in > 120);
  CHECK(peak_out < 40);
  for (const StampedPose& p : synthGroundTruth("robot", 300, 3)) {
    CHECK(std::abs(p.T_world_cam.translation().z() - 0.6) < 1e-12);
    CHECK((p.T_world_cam.linear().col(1) - Eigen::Vector3d(0, 0, -1)).norm() < 1e-12);  // level: camera +Y is world down
  }
}

TEST_CASE("Exposure changes and motion blur act where the scenarios say", "[synth]") {
  SequenceOptions o;
  o.frames = 200;
  const Sequence lit("lighting", o);
  o.exposure = false;
  const Sequence flat("lighting", o);
  const double gain = lit.scenario().exposureGain(frameTime(130));
  REQUIRE(gain < 0.5);
  const double ratio = cv::mean(lit.frame(130).rgb)[1] / cv::mean(flat.frame(130).rgb)[1];
  CHECK(ratio == Approx(gain).epsilon(0.1));
  CHECK(cv::mean(lit.frame(50).rgb)[1] / cv::mean(flat.frame(50).rgb)[1] == Approx(lit.scenario().exposureGain(frameTime(50))).epsilon(0.05));

  SequenceOptions b;
  b.frames = 200;
  b.noise = false;
  const Sequence blur("fast-rotation", b);
  b.motion_blur_ms = 0;
  const Sequence sharp("fast-rotation", b);
  REQUIRE(blur.motionBlurMs() == 10);
  auto detail = [](const cv::Mat& bgr) {
    cv::Mat g, lap;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    cv::Laplacian(g, lap, CV_32F);
    return cv::mean(cv::abs(lap))[0];
  };
  CHECK(detail(blur.frame(130).rgb) < 0.8 * detail(sharp.frame(130).rgb));  // fast burst: blurred
  CHECK(detail(blur.frame(20).rgb) > 0.9 * detail(sharp.frame(20).rgb));    // slow part: almost sharp
}

TEST_CASE("rgbdvo synth writes a TUM folder the TUM driver replays exactly", "[synth]") {
  const auto dir = rgbdvo::test::tempDir("synth_tum");
  const std::string cmd = rgbdvo::test::binPath("rgbdvo") + " synth --scenario low-texture --frames 4 --seed 3 --quiet --out " + dir.string();
  REQUIRE(std::system(cmd.c_str()) == 0);
  SequenceOptions o;
  o.frames = 4;
  o.seed = 3;
  const Sequence seq("low-texture", o);
  const auto src = makeTumSource(dir.string(), SourceOptions{});
  for (int i = 0; i < 4; ++i) {
    const SourceItem it = src->next();
    REQUIRE(it.kind == SourceItem::Kind::kFrame);
    const Frame f = seq.frame(i);
    CHECK(it.frame.utime == f.utime);
    CHECK(sameMat(it.frame.rgb, f.rgb));
    CHECK(sameMat(it.frame.depth, f.depth));
  }
  CHECK(src->next().kind == SourceItem::Kind::kEnd);
  const Trajectory gt = readTumTrajectory((dir / "groundtruth.txt").string());
  const Trajectory expect = synthGroundTruth("low-texture", 4, 3);
  REQUIRE(gt.size() == 4);
  for (int i = 0; i < 4; ++i) {
    CHECK(gt[i].t_s == Approx(expect[i].t_s).margin(1e-6));
    CHECK((gt[i].T_world_cam.translation() - expect[i].T_world_cam.translation()).norm() < 1e-7);
    CHECK(Eigen::AngleAxisd(gt[i].T_world_cam.rotation().transpose() * expect[i].T_world_cam.rotation()).angle() < 1e-7);
  }
  const CameraIntrinsics c = loadCameraFile((dir / "camera.yaml").string());
  CHECK(c.fx == 525);
  CHECK(c.cy == 239.5);
  CHECK(c.depth_scale == 5000);
  CHECK(std::filesystem::exists(dir / "associations.txt"));
  // An unknown scenario is a usage error naming the known ones.
  const std::string bad = rgbdvo::test::binPath("rgbdvo") + " synth --scenario nope --out " + dir.string() + " 2>/dev/null";
  CHECK(WEXITSTATUS(std::system(bad.c_str())) == 2);
  std::filesystem::remove_all(dir);
}

TEST_CASE("synth:NAME streams the scenario's frames and names the known scenarios on error", "[synth]") {
  SourceOptions so;
  so.frames = 3;
  so.seed = 5;
  const auto src = openSource("synth:fast-rotation", so);
  CHECK(src->describe().find("fast-rotation") != std::string::npos);
  CHECK(src->camera().fx == 525);
  SequenceOptions o;
  o.frames = 3;
  o.seed = 5;
  const Sequence seq("fast-rotation", o);
  for (int i = 0; i < 3; ++i) {
    const SourceItem it = src->next();
    REQUIRE(it.kind == SourceItem::Kind::kFrame);
    CHECK(it.frame.seq == static_cast<uint64_t>(i));
    CHECK(sameMat(it.frame.rgb, seq.frame(i).rgb));
    CHECK(validateFrame(it.frame, 640, 480).empty());
  }
  CHECK(src->next().kind == SourceItem::Kind::kEnd);
  try {
    openSource("synth:nope", so);
    FAIL("expected SourceError");
  } catch (const SourceError& e) {
    const std::string m = e.what();
    CHECK(m.find("nope") != std::string::npos);
    CHECK(m.find("low-texture") != std::string::npos);
  }
  CHECK_THROWS_AS(synthGroundTruth("nope"), std::invalid_argument);
}

TEST_CASE("VO on textured, 300 frames: ATE RMSE at most 1 cm", "[synth][vo]") {
  const Sequence seq("textured");
  Odometry vo(seq.camera(), resolveParams("op2"));
  Trajectory est;
  int failed = 0;
  for (int i = 0; i < seq.size(); ++i) {
    const FrameResult r = vo.process(seq.frame(i));
    failed += r.status != VoStatus::kSuccess && r.status != VoStatus::kFirstFrame;
    est.push_back({r.utime * 1e-6, r.T_world_cur});
  }
  const AteResult ate = computeAte(seq.groundTruth(), est);
  std::cout << "VO (op2) on synth:textured, 300 frames: ATE RMSE " << ate.rmse_m << " m, max " << ate.max_m << " m, " << failed << " failed frames\n";
  CHECK(ate.matched == 300);
  CHECK(failed == 0);
  CHECK(ate.rmse_m <= 0.01);
}

TEST_CASE("VO on low-texture: the segment drops below 50 survivors, the rest stays above", "[synth][vo]") {
  const FrameRange hard = synthHardSegment("low-texture");
  for (const char* params : {"op2", "manual"}) {
    const Sequence seq("low-texture");
    Odometry vo(seq.camera(), resolveParams(params));
    std::ostringstream counts;
    int bad_in = 0, bad_out = 0;
    for (int i = 0; i < seq.size(); ++i) {
      const FrameResult r = vo.process(seq.frame(i));
      counts << (i % 20 == 0 ? "\n  " : " ") << i << ":" << r.survivors();
      if (i == 0) continue;
      if (hard.contains(i)) bad_in += r.survivors() >= 50;
      else bad_out += r.survivors() < 50;
    }
    std::cout << "VO (" << params << ") survivors per frame on synth:low-texture (segment " << hard.begin << "-" << hard.end - 1 << "):" << counts.str() << "\n";
    INFO(params);
    CHECK(bad_in == 0);
    CHECK(bad_out == 0);
  }
}
