/// Test-only frame sources for the runtime and LCM tests: small textured frames made on the fly,
/// with scripted bad frames, failures, and an optional "live" flag (no pacing, drop-oldest).
#pragma once

#include "drivers/frame_source.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <string>

namespace rgbdvo::test {

/// A 160x120 camera (ROS default intrinsics scaled by 1/4).
inline CameraIntrinsics smallCamera() {
  CameraIntrinsics c;
  c.fx = c.fy = 131.25;
  c.cx = 79.5;
  c.cy = 59.5;
  c.width = 160;
  c.height = 120;
  c.depth_scale = 5000;
  return c;
}

/// A seeded blob texture over a fronto-parallel plane at 1.5 m, sliding 1 pixel per frame:
/// cheap, valid for the VO, and with keypoints to track.
inline Frame makeSmallFrame(uint64_t seq, int64_t utime, const CameraIntrinsics& cam = smallCamera()) {
  Frame f;
  f.seq = seq;
  f.utime = utime;
  cv::Mat coarse(cam.height / 8 + 1, (cam.width + 256) / 8 + 1, CV_8UC3);
  cv::RNG rng(0x1234);
  rng.fill(coarse, cv::RNG::UNIFORM, 0, 256);
  cv::Mat wide;
  cv::resize(coarse, wide, cv::Size(coarse.cols * 8, coarse.rows * 8), 0, 0, cv::INTER_LINEAR);
  const int x0 = static_cast<int>(seq % 256);
  wide(cv::Rect(x0, 0, cam.width, cam.height)).copyTo(f.rgb);
  f.depth = cv::Mat(cam.height, cam.width, CV_16UC1, cv::Scalar(static_cast<int>(1.5 * cam.depth_scale)));
  f.source_name = "fake#" + std::to_string(seq);
  return f;
}

struct FakeSourceOptions {
  uint64_t frames = 100;          ///< items to deliver before kEnd (0 = endless)
  int64_t utime0 = 1'000'000;     ///< first utime, microseconds
  int64_t period_us = 33'333;     ///< utime step
  bool live = false;              ///< isLive()
  std::set<uint64_t> bad;         ///< seqs delivered as kBadFrame
  int64_t fail_at = -1;           ///< deliver kFailed instead of this seq (-1 = never)
  CameraIntrinsics camera = smallCamera();
};

class FakeSource : public FrameSource {
 public:
  explicit FakeSource(FakeSourceOptions o, std::atomic<uint64_t>* produced = nullptr) : o_(std::move(o)), produced_(produced) {}
  SourceItem next() override {
    SourceItem it;
    if (o_.frames > 0 && seq_ >= o_.frames) return it;  // kEnd
    if (o_.fail_at >= 0 && seq_ == static_cast<uint64_t>(o_.fail_at)) {
      it.kind = SourceItem::Kind::kFailed;
      it.error = "fake: device gone at frame " + std::to_string(seq_);
      return it;
    }
    const uint64_t s = seq_++;
    if (produced_) produced_->fetch_add(1);
    if (o_.bad.count(s)) {
      it.kind = SourceItem::Kind::kBadFrame;
      it.error = "fake/depth_" + std::to_string(s) + ".png: corrupt PNG";
      return it;
    }
    it.kind = SourceItem::Kind::kFrame;
    it.frame = makeSmallFrame(s, o_.utime0 + static_cast<int64_t>(s) * o_.period_us, o_.camera);
    return it;
  }
  CameraIntrinsics camera() const override { return o_.camera; }
  std::string describe() const override { return "fake (" + std::to_string(o_.frames) + " frames)"; }
  bool isLive() const override { return o_.live; }

 private:
  FakeSourceOptions o_;
  std::atomic<uint64_t>* produced_;
  uint64_t seq_ = 0;
};

/// Writes `n` small frames (makeSmallFrame) as a TUM folder `dir` (rgb.txt, depth.txt, rgb/,
/// depth/, camera.yaml with smallCamera()), stamps 1.0 + i * period_s seconds, for tests of
/// `rgbdvo run --source tum:DIR` that need neither the shared data nor the synthetic bench.
inline void writeSmallTumFolder(const std::filesystem::path& dir, int n, double period_s = 1.0 / 30) {
  namespace fs = std::filesystem;
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  const CameraIntrinsics cam = smallCamera();
  std::ofstream(dir / "camera.yaml") << "fx: " << cam.fx << "\nfy: " << cam.fy << "\ncx: " << cam.cx << "\ncy: " << cam.cy
                                     << "\nwidth: " << cam.width << "\nheight: " << cam.height
                                     << "\ndepth_scale: " << cam.depth_scale << "\n";
  std::ofstream rgb(dir / "rgb.txt"), depth(dir / "depth.txt");
  rgb << "# color images\n";
  depth << "# depth maps\n";
  for (int i = 0; i < n; ++i) {
    char stamp[32];
    std::snprintf(stamp, sizeof stamp, "%.6f", 1.0 + i * period_s);
    const Frame f = makeSmallFrame(static_cast<uint64_t>(i), 0, cam);
    cv::imwrite((dir / "rgb" / (std::string(stamp) + ".png")).string(), f.rgb);
    cv::imwrite((dir / "depth" / (std::string(stamp) + ".png")).string(), f.depth);
    rgb << stamp << " rgb/" << stamp << ".png\n";
    depth << stamp << " depth/" << stamp << ".png\n";
  }
}

}  // namespace rgbdvo::test
