// bench_synth: speed of the synthetic renderer (whole frames: render + sensor model) with 1 and
// 2 threads, and AKAZE keypoint counts per frame on synthetic vs real TUM frames.
//
//   build/bin/bench_synth [--scenario textured] [--frames 60] [--first 0] [--reps 5]   speed
//   build/bin/bench_synth --motion                                              scenario speeds
//   build/bin/bench_synth --vo [--scenario low-texture] [--params op2] [--per-frame]  VO survivors, ATE
//   build/bin/bench_synth --keypoints [--scenario textured] [--step 10]
//                         [--tum ../shared/data/tum_fr1_xyz] [--per-frame]      keypoints
#include "config/config.hpp"
#include "core/metrics.hpp"
#include "core/odometry.hpp"
#include "drivers/synth_sequence.hpp"
#include "tools/app/cli.hpp"

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>
#include <ctime>

using namespace rgbdvo;
using Clock = std::chrono::steady_clock;

namespace {

// $RGBDVO_DATA, else ../shared/data beside the source tree (as the tests).
std::string dataRoot() {
  if (const char* e = std::getenv("RGBDVO_DATA"); e && *e) return e;
  return (std::filesystem::path(__FILE__).parent_path().parent_path().parent_path().parent_path() / "shared" / "data").lexically_normal().string();
}

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// CPU time of the whole process (all threads), seconds.
double cpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

struct Stats {
  double min = 0, p10 = 0, median = 0, p90 = 0, max = 0, mean = 0;
  size_t n = 0;
};

Stats stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.n = v.size();
  s.min = v.front();
  s.max = v.back();
  s.p10 = v[v.size() / 10];
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  s.p90 = v[std::min(v.size() - 1, v.size() * 9 / 10)];
  for (double x : v) s.mean += x / v.size();
  return s;
}

int akazeCount(const cv::Mat& bgr, double threshold) {
  static thread_local cv::Ptr<cv::AKAZE> ak = cv::AKAZE::create();
  ak->setThreshold(threshold);
  cv::Mat gray;
  if (bgr.channels() == 3) cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  else gray = bgr;
  std::vector<cv::KeyPoint> kp;
  ak->detect(gray, kp);
  return static_cast<int>(kp.size());
}

void printCounts(const std::string& what, const std::vector<double>& c13, const std::vector<double>& c20) {
  for (auto [th, v] : {std::pair<double, const std::vector<double>*>{0.0013, &c13}, {0.002, &c20}}) {
    const Stats s = stats(*v);
    std::printf("%-34s AKAZE %.4f: n=%3zu  min %4.0f  p10 %4.0f  median %4.0f  p90 %4.0f  max %4.0f  mean %4.0f\n", what.c_str(), th, s.n, s.min, s.p10, s.median, s.p90, s.max, s.mean);
  }
}

int runKeypoints(const cli::Args& a) {
  const std::string scenario = a.get("scenario", "textured");
  const int step = static_cast<int>(a.getInt("step", 10));
  const int first = static_cast<int>(a.getInt("first", 0));
  synth::SequenceOptions o;
  o.frames = static_cast<int>(a.getInt("frames", 0));
  o.seed = static_cast<uint64_t>(a.getInt("seed", 0));
  synth::Sequence seq(scenario, o);
  const synth::FrameRange hard = seq.scenario().info().hard;
  std::vector<double> c13, c20, h13, h20;
  for (int i = first; i < seq.size(); i += step) {
    const Frame f = seq.frame(i);
    const int n13 = akazeCount(f.rgb, 0.0013), n20 = akazeCount(f.rgb, 0.002);
    if (a.flag("per-frame"))
      std::printf("frame %3d%s  AKAZE 0.0013: %4d  0.002: %4d  textured view %5.1f%%\n", i, hard.contains(i) ? " (hard)" : "       ", n13, n20, 100 * seq.texturedFraction(i));
    (hard.contains(i) ? h13 : c13).push_back(n13);
    (hard.contains(i) ? h20 : c20).push_back(n20);
  }
  printCounts("synth:" + scenario + (hard.empty() ? "" : " outside segment"), c13, c20);
  if (!hard.empty()) printCounts("synth:" + scenario + " segment [" + std::to_string(hard.begin) + "," + std::to_string(hard.end) + ")", h13, h20);

  std::string tum = a.get("tum", dataRoot() + "/tum_fr1_xyz");
  if (!std::filesystem::exists(tum + "/rgb.txt")) {
    std::printf("real TUM frames: %s/rgb.txt not found, skipped\n", tum.c_str());
    return 0;
  }
  std::ifstream in(tum + "/rgb.txt");
  std::string line;
  std::vector<std::string> files;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    double t;
    std::string f;
    if (is >> t >> f) files.push_back(f);
  }
  const int tum_step = static_cast<int>(a.getInt("tum-step", 3));
  std::vector<double> r13, r20;
  for (size_t i = 0; i < files.size(); i += tum_step) {
    const cv::Mat img = cv::imread(tum + "/" + files[i], cv::IMREAD_COLOR);
    if (img.empty()) continue;
    r13.push_back(akazeCount(img, 0.0013));
    r20.push_back(akazeCount(img, 0.002));
  }
  printCounts("real " + std::filesystem::path(tum).filename().string(), r13, r20);
  return 0;
}

// Translational and angular speed of every scenario's ground truth (frame to frame, 30 Hz).
int runMotion(const cli::Args& a) {
  const uint64_t seed = static_cast<uint64_t>(a.getInt("seed", 0));
  for (const std::string& name : synth::scenarioNames()) {
    const synth::Scenario sc(name, seed);
    const Trajectory gt = sc.groundTruth(sc.info().default_frames);
    std::vector<double> v, w;
    for (size_t i = 1; i < gt.size(); ++i) {
      const Eigen::Isometry3d d = gt[i - 1].T_world_cam.inverse() * gt[i].T_world_cam;
      const double dt = gt[i].t_s - gt[i - 1].t_s;
      v.push_back(d.translation().norm() / dt);
      w.push_back(Eigen::AngleAxisd(d.rotation()).angle() * 180.0 / M_PI / dt);
    }
    const Stats sv = stats(v), sw = stats(w);
    std::printf("%-14s speed m/s: mean %.2f median %.2f max %.2f   angular deg/s: mean %.1f median %.1f max %.1f\n", name.c_str(), sv.mean, sv.median, sv.max, sw.mean, sw.median, sw.max);
  }
  return 0;
}

// The odometry over a scenario: per-frame survivors of both RANSAC loops (the on-line tuner's
// trigger counts them), the designated segment against the rest, and the ATE.
int runVo(const cli::Args& a) {
  const std::string scenario = a.get("scenario", "textured");
  synth::SequenceOptions o;
  o.frames = static_cast<int>(a.getInt("frames", 0));
  o.seed = static_cast<uint64_t>(a.getInt("seed", 0));
  const std::string pname = a.get("params", kDefaultParams);
  const VoParams params = resolveParams(pname);
  const int trigger = static_cast<int>(a.getInt("trigger", 50));
  synth::Sequence seq(scenario, o);
  const synth::FrameRange hard = seq.scenario().info().hard;
  Odometry vo(seq.camera(), params);
  Trajectory est;
  int seg_max = -1, rest_min = 1 << 30, seg_below = 0, rest_above = 0, rest_n = 0;
  std::string line;
  for (int i = 0; i < seq.size(); ++i) {
    const FrameResult r = vo.process(seq.frame(i));
    est.push_back({static_cast<double>(r.utime) * 1e-6, r.T_world_cur});
    const int n = r.survivors();
    if (a.flag("per-frame"))
      std::printf("frame %3d%s  detected %4d  with depth %4d  matched %4d  survivors %4d  %s\n", i, hard.contains(i) ? " (hard)" : "       ", r.n_detected, r.n_with_depth, r.n_matched, n,
                  toString(r.status));
    if (i == 0) continue;  // the first frame has no reference
    if (hard.contains(i)) {
      seg_max = std::max(seg_max, n);
      seg_below += n < trigger;
    } else {
      rest_min = std::min(rest_min, n);
      rest_above += n >= trigger;
      ++rest_n;
    }
  }
  std::printf("synth:%s seed %llu, %d frames, params %s\n", scenario.c_str(), static_cast<unsigned long long>(o.seed), seq.size(), pname.c_str());
  if (!hard.empty())
    std::printf("  segment [%d, %d): %d of %d frames below %d survivors (max %d); rest: %d of %d frames at or above (min %d)\n", hard.begin, hard.end, seg_below, hard.size(), trigger,
                seg_max, rest_above, rest_n, rest_min);
  else
    std::printf("  survivors: min %d over frames 1..%d\n", rest_min, seq.size() - 1);
  const AteResult ate = computeAte(seq.groundTruth(), est);
  std::printf("  ATE rmse %.4f m  max %.4f m  (%zu poses, SE(3) alignment)\n", ate.rmse_m, ate.max_m, ate.matched);
  return 0;
}

int runSpeed(const cli::Args& a) {
  const std::string scenario = a.get("scenario", "textured");
  const int frames = static_cast<int>(a.getInt("frames", 60));
  const int reps = static_cast<int>(a.getInt("reps", 5));
  const int first = static_cast<int>(a.getInt("first", 0));
  std::printf("synthetic renderer speed: scenario %s, frames %d-%d of 640x480 per repetition, %d repetitions, hardware threads %u\n", scenario.c_str(), first, first + frames - 1,
              reps, std::thread::hardware_concurrency());
  std::vector<int> thread_counts{1, 2};
  std::vector<std::unique_ptr<synth::Sequence>> seqs;
  for (int t : thread_counts) {
    synth::SequenceOptions o;
    o.threads = t;
    o.frames = first + std::max(frames, 1);
    if (a.has("blur-ms")) o.motion_blur_ms = a.getDouble("blur-ms", 0);
    const auto t0 = Clock::now();
    seqs.push_back(std::make_unique<synth::Sequence>(scenario, o));
    std::printf("  scene build (threads %d): %.2f s\n", t, seconds(t0, Clock::now()));
  }
  // Interleave the thread counts within each repetition so that both see the same machine load.
  std::vector<std::vector<double>> fps(thread_counts.size()), render_fps(thread_counts.size()), cpu_ms(thread_counts.size());
  for (int r = 0; r < reps; ++r) {
    for (size_t k = 0; k < seqs.size(); ++k) {
      const auto t0 = Clock::now();
      const double c0 = cpuSeconds();
      size_t bytes = 0;
      for (int i = first; i < seqs[k]->size(); ++i) bytes += seqs[k]->frame(i).rgb.total();
      fps[k].push_back(frames / seconds(t0, Clock::now()));
      cpu_ms[k].push_back(1e3 * (cpuSeconds() - c0) / frames);
      synth::RenderedView v;
      const auto t1 = Clock::now();
      for (int i = first; i < seqs[k]->size(); ++i) seqs[k]->renderClean(i, v);
      render_fps[k].push_back(frames / seconds(t1, Clock::now()));
      (void)bytes;
    }
  }
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) > 0) std::printf("  machine load average (1 min) at the end: %.2f on %u hardware threads\n", load[0], std::thread::hardware_concurrency());
  for (size_t k = 0; k < seqs.size(); ++k) {
    const Stats s = stats(fps[k]), rs = stats(render_fps[k]), cs = stats(cpu_ms[k]);
    std::printf("  threads %d: whole frame (render + sensor%s) fps median %.1f  min %.1f  max %.1f;  ray casting only fps median %.1f  min %.1f  max %.1f;  CPU per whole frame (all threads) median %.1f ms  min %.1f  max %.1f\n",
                thread_counts[k], seqs[k]->motionBlurMs() > 0 ? " + motion blur" : "", s.median, s.min, s.max, rs.median, rs.min, rs.max, cs.median, cs.min, cs.max);
  }
  if (seqs.size() == 2)
    std::printf("  speed-up 2 vs 1 threads (median of per-repetition ratios): %.2f\n", [&] {
      std::vector<double> q;
      for (int r = 0; r < reps; ++r) q.push_back(fps[1][r] / fps[0][r]);
      return stats(q).median;
    }());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const cli::Args a(std::vector<std::string>(argv + 1, argv + argc), {"keypoints", "per-frame", "motion", "vo"}, {"scenario", "frames", "reps", "step", "first", "tum", "tum-step", "seed", "blur-ms", "params", "trigger"});
    if (a.flag("motion")) return runMotion(a);
    if (a.flag("vo")) return runVo(a);
    return a.flag("keypoints") ? runKeypoints(a) : runSpeed(a);
  } catch (const cli::UsageError& e) {
    std::cerr << "bench_synth: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_synth: error: " << e.what() << "\n";
    return 1;
  }
}
