// bench_vo: rgbdvo (paper's three parameter sets) against OpenCV contrib's rgbd::RgbdOdometry
// on the shared TUM folders. Prints ATE, RPE and ms per frame (per stage for rgbdvo); the
// median over repetitions (rgbdvo: one RANSAC seed per repetition, so the ATE spread is the
// seed's effect). Frames are loaded into memory first: times exclude PNG decoding.
//
//   build/bin/bench_vo [--data DIR] [--reps N] [--sequences tum_fr1_xyz,tum_fr1_rpy]
#include "core/metrics.hpp"
#include "core/odometry.hpp"
#include "core/trajectory.hpp"
#include "drivers/frame_source.hpp"
#include "tools/app/cli.hpp"

#ifdef RGBDVO_HAVE_CV_RGBD
#include <opencv2/rgbd.hpp>
#endif
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct RunStats {
  double ate = 0, rpe_t = 0, rpe_r = 0, rpe1_t = 0, ms = 0;
  StageTimesMs stage;  // medians
  int failed = 0, raised_past_10cm = 0, frames = 0;
  double max_de1 = 0;
};

RunStats evaluate(const Trajectory& gt, const Trajectory& est) {
  RunStats s;
  s.ate = computeAte(gt, est).rmse_m;
  const RpeResult r = computeRpeSeconds(gt, est, 1.0);
  s.rpe_t = r.trans_rmse_m;
  s.rpe_r = r.rot_rmse_deg;
  s.rpe1_t = computeRpeFrames(gt, est, 1).trans_rmse_m;
  return s;
}

RunStats runRgbdvo(const std::vector<Frame>& frames, const CameraIntrinsics& cam, const VoParams& p, const Trajectory& gt) {
  Odometry odo(cam, p);
  Trajectory est;
  std::vector<double> tot, det, dep, mat, r1, r2, ref;
  int failed = 0, raised = 0;
  double max_de1 = 0;
  for (const auto& f : frames) {
    const FrameResult r = odo.process(f);
    est.push_back({f.utime * 1e-6, r.T_world_cur});
    tot.push_back(r.times.total);
    det.push_back(r.times.detect);
    dep.push_back(r.times.depth);
    mat.push_back(r.times.match);
    r1.push_back(r.times.ransac1);
    r2.push_back(r.times.ransac2);
    ref.push_back(r.times.refine);
    if (r.status != VoStatus::kSuccess && r.status != VoStatus::kFirstFrame) ++failed;
    if (r.d_e1_used_m > 0.1) ++raised;
    max_de1 = std::max(max_de1, r.d_e1_used_m);
  }
  RunStats s = evaluate(gt, est);
  s.ms = median(tot);
  s.stage = {median(det), median(dep), median(mat), median(r1), median(r2), median(ref), s.ms};
  s.failed = failed;
  s.raised_past_10cm = raised;
  s.max_de1 = max_de1;
  s.frames = static_cast<int>(frames.size());
  return s;
}

#ifdef RGBDVO_HAVE_CV_RGBD
RunStats runCvRgbd(const std::vector<Frame>& frames, const CameraIntrinsics& cam, const Trajectory& gt) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Ptr<cv::rgbd::RgbdOdometry> odo = cv::rgbd::RgbdOdometry::create(K);
  Trajectory est;
  std::vector<double> tot;
  int failed = 0;
  Eigen::Isometry3d T_world_prev = Eigen::Isometry3d::Identity();
  cv::Mat prev_gray, prev_depth;
  for (const auto& f : frames) {
    const auto t0 = std::chrono::steady_clock::now();
    cv::Mat gray, depth;
    cv::cvtColor(f.rgb, gray, cv::COLOR_BGR2GRAY);
    f.depth.convertTo(depth, CV_32FC1, 1.0 / cam.depth_scale);
    depth.setTo(std::numeric_limits<float>::quiet_NaN(), f.depth == 0);
    Eigen::Isometry3d T_world_cur = T_world_prev;
    if (!prev_gray.empty()) {
      cv::Mat Rt;
      // dst_p = Rt * src_p with src = current, dst = previous: Rt = T_prev_cur.
      if (odo->compute(gray, depth, cv::Mat(), prev_gray, prev_depth, cv::Mat(), Rt)) {
        Eigen::Matrix4d M;
        cv::cv2eigen(Rt, M);
        T_world_cur = T_world_prev * Eigen::Isometry3d(M);
      } else {
        ++failed;
      }
    }
    tot.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    est.push_back({f.utime * 1e-6, T_world_cur});
    T_world_prev = T_world_cur;
    prev_gray = gray;
    prev_depth = depth;
  }
  RunStats s = evaluate(gt, est);
  s.ms = median(tot);
  s.failed = failed;
  s.frames = static_cast<int>(frames.size());
  return s;
}
#endif

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    cli::Args args(std::vector<std::string>(argv + 1, argv + argc), {"help"}, {"data", "reps", "sequences"});
    if (args.flag("help")) {
      std::cout << "usage: bench_vo [--data DIR] [--reps N] [--sequences a,b]\n";
      return 0;
    }
    std::string data = args.get("data", std::getenv("RGBDVO_DATA") ? std::getenv("RGBDVO_DATA") : "../shared/data");
    const int reps = static_cast<int>(args.getInt("reps", 5));
    const auto seqs = split(args.get("sequences", "tum_fr1_xyz,tum_fr1_rpy"));
    for (const auto& name : seqs) {
      const fs::path dir = fs::path(data) / name;
      if (!fs::exists(dir)) {
        std::cout << name << ": skipped (" << dir << " not found)\n";
        continue;
      }
      auto src = openSource("tum:" + dir.string());
      const CameraIntrinsics cam = src->camera();
      std::vector<Frame> frames;
      for (;;) {
        SourceItem it = src->next();
        if (it.kind == SourceItem::Kind::kFrame) frames.push_back(std::move(it.frame));
        else if (it.kind == SourceItem::Kind::kBadFrame) std::cerr << "warning: " << it.error << "\n";
        else break;
      }
      const Trajectory gt = readTumTrajectory((dir / "groundtruth.txt").string());
      std::printf("\n%s: %zu frames, %d repetitions (rgbdvo: RANSAC seeds 1..%d), camera fx=%.1f\n", name.c_str(),
                  frames.size(), reps, reps, cam.fx);
      std::printf("%-14s %9s %15s %9s %9s %9s %8s | %6s %6s %6s %6s %6s %6s | %s\n", "method", "ATE[m]", "ATE range", "RPE1s[m]",
                  "RPE1s[deg]", "RPE1f[m]", "ms/frame", "detect", "depth", "match", "rans1", "rans2", "refine", "failed, dE1>0.1m, max dE1");
      for (const std::string set : {"manual", "op1", "op2"}) {
        std::vector<RunStats> runs;
        for (int r = 0; r < reps; ++r) {
          VoParams p = namedParams(set);
          p.seed = static_cast<uint64_t>(r + 1);
          runs.push_back(runRgbdvo(frames, cam, p, gt));
        }
        auto med = [&](auto f) {
          std::vector<double> v;
          for (const auto& s : runs) v.push_back(f(s));
          return median(v);
        };
        double lo = 1e9, hi = 0;
        for (const auto& s : runs) lo = std::min(lo, s.ate), hi = std::max(hi, s.ate);
        std::printf("rgbdvo %-7s %9.4f  %6.4f-%6.4f %9.4f %9.3f %9.4f %8.1f | %6.1f %6.2f %6.2f %6.2f %6.2f %6.3f | %d, %d, %.3f\n",
                    set.c_str(), med([](auto& s) { return s.ate; }), lo, hi, med([](auto& s) { return s.rpe_t; }),
                    med([](auto& s) { return s.rpe_r; }), med([](auto& s) { return s.rpe1_t; }), med([](auto& s) { return s.ms; }),
                    med([](auto& s) { return s.stage.detect; }), med([](auto& s) { return s.stage.depth; }),
                    med([](auto& s) { return s.stage.match; }), med([](auto& s) { return s.stage.ransac1; }),
                    med([](auto& s) { return s.stage.ransac2; }), med([](auto& s) { return s.stage.refine; }), runs[0].failed,
                    runs[0].raised_past_10cm, runs[0].max_de1);
      }
#ifdef RGBDVO_HAVE_CV_RGBD
      std::vector<double> ms;
      RunStats cvs;
      for (int r = 0; r < reps; ++r) {
        cvs = runCvRgbd(frames, cam, gt);
        ms.push_back(cvs.ms);
      }
      std::printf("%-14s %9.4f  %13s %9.4f %9.3f %9.4f %8.1f | (deterministic; %d failed)\n", "cv::RgbdOdom", cvs.ate, "-", cvs.rpe_t,
                  cvs.rpe_r, cvs.rpe1_t, median(ms), cvs.failed);
#else
      std::printf("cv::rgbd::RgbdOdometry: not built (libopencv-contrib-dev missing)\n");
#endif
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_vo: error: " << e.what() << "\n";
    return 1;
  }
}
