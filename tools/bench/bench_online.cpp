// bench_online: the on-line tuner measured (trigger to applied, the trajectory with and without it).
//
// Studies (--study, comma-separated; default all):
//   floor   live VO cost of detecting at the tuner's floor (detect_floor_tau = tau_lo) and
//           selecting by response, vs detecting at tau_A: both odometries process every frame,
//           in alternating order, so machine load hits both alike; ratio per frame.
//   cvthreads  the live VO's ms/frame with 1 OpenCV thread (online_tuner.opencv_threads: the
//           tuner gets the other core) vs OpenCV's default, per frame, alternating.
//   knob    which second AKAZE knob moves the surviving-keypoint count more on low-texture
//           frames: mean survivors over windows for each sublevels / diffusivity / octaves value.
//   cost    what a job's pieces cost: scoring the parameters in force on a cold window (distance
//           tables), a warm candidate, one re-detection per frame for another knob value.
//   online  replay with and without the tuner: triggers, trigger-to-applied (median, max),
//           survivors after the first trigger, RPE per frame, ATE, and the VO latency p99 of
//           the frames inside a job against the same frames of the run without the tuner.
//   latency jobs back to back on unchanged parameters (dry run) vs no tuner: VO p99 ratio.
//   paced   paced replay: dropped frames with and without the tuner.
// Scenarios (--scenarios): NAME = tum folder under --data (tum_fr1_rpy, tum_fr1_xyz), NAME-dark
// (that folder with frames [--dark-from, --dark-to) darkened by --dark-gain and blurred by
// --dark-blur: texture removed, the stand-in for the synthetic low-texture scenario), or
// synth:NAME (drivers' synthetic scenarios, when built).
//
//   build/bin/bench_online [--data DIR] [--study floor,cvthreads,knob,cost,online] [--reps N]
//       [--scenarios tum_fr1_rpy,tum_fr1_rpy-dark,tum_fr1_xyz] [--params op2] [--threads 1]
//       [--budget-ms 1000] [--knob none|sublevels|diffusivity|octaves] [--cv-threads N]
//       [--fitness self|rpe] [--trigger 50] [--cooldown-s 2] [--nice 5]
#include "config/config.hpp"
#include "core/stopwatch.hpp"
#include "core/metrics.hpp"
#include "core/odometry.hpp"
#include "core/trajectory.hpp"
#include "drivers/frame_source.hpp"
#include "drivers/synth_scenario.hpp"
#include "tools/app/cli.hpp"
#include "tools/app/online_hook.hpp"
#include "tools/app/run_eval.hpp"
#include "tools/app/runtime.hpp"
#include "tools/app/sinks.hpp"
#include "tuner/online_tuner.hpp"
#include "tuner/window_evaluator.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <thread>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <sstream>

using namespace rgbdvo;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {


double quant(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (pos - i) * (v[i + 1] - v[i]);
}
double median(const std::vector<double>& v) { return quant(v, 0.5); }
double mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}
std::string spread(const std::vector<double>& v, int prec = 3) {
  std::ostringstream os;
  os << std::setprecision(prec) << median(v);
  if (v.size() > 1) os << " [" << quant(v, 0) << ".." << quant(v, 1) << "]";
  return os.str();
}

// ------------------------------------------------------------------------------- scenarios

struct Scenario {
  std::string name;
  CameraIntrinsics cam;
  std::vector<Frame> frames;
  Trajectory gt;
  int hard_from = -1, hard_to = -1;  // degraded / hard segment, frames
};

struct DarkOptions {
  double gain = 0.3, blur = 1.5;
  int from = 25, to = 55;
};

// Texture removal: contrast towards black by `gain` and a Gaussian blur of `sigma` pixels.
void degrade(Frame& f, double gain, double sigma) {
  cv::Mat out;
  f.rgb.convertTo(out, CV_8UC3, gain);
  if (sigma > 0) cv::GaussianBlur(out, out, cv::Size(0, 0), sigma);
  f.rgb = out;
}

Scenario loadScenario(const std::string& name, const std::string& data, const DarkOptions& dark) {
  Scenario sc;
  sc.name = name;
  std::string spec, base = name;
  bool is_dark = false;
  if (name.rfind("synth:", 0) == 0) {
    spec = name;
  } else {
    if (base.size() > 5 && base.compare(base.size() - 5, 5, "-dark") == 0) {
      base.resize(base.size() - 5);
      is_dark = true;
    }
    spec = "tum:" + (fs::path(data) / base).string();
  }
  std::unique_ptr<FrameSource> src = openSource(spec);
  sc.cam = src->camera();
  for (;;) {
    SourceItem it = src->next();
    if (it.kind == SourceItem::Kind::kEnd) break;
    if (it.kind == SourceItem::Kind::kFailed) throw std::runtime_error(spec + ": " + it.error);
    if (it.kind == SourceItem::Kind::kFrame) sc.frames.push_back(std::move(it.frame));
  }
  sc.gt = sourceGroundTruth(spec, *src, static_cast<int>(sc.frames.size()), 0).traj;
  if (name.rfind("synth:", 0) == 0) {
    const synth::ScenarioInfo& info = synth::scenarioInfo(name.substr(6));
    if (!info.hard.empty()) {
      sc.hard_from = info.hard.begin;
      sc.hard_to = std::min(static_cast<int>(sc.frames.size()), info.hard.end);
    }
  }
  if (is_dark) {
    sc.hard_from = std::max(0, dark.from);
    sc.hard_to = std::min(static_cast<int>(sc.frames.size()), dark.to);
    for (int i = sc.hard_from; i < sc.hard_to; ++i) degrade(sc.frames[i], dark.gain, dark.blur);
  }
  return sc;
}

/// Replays preloaded frames; utimes stretched by `stretch` (paced replay at a rate this machine sustains).
class MemorySource : public FrameSource {
 public:
  MemorySource(const Scenario& sc, double stretch) : sc_(sc), stretch_(stretch) {}
  SourceItem next() override {
    SourceItem it;
    if (i_ >= sc_.frames.size()) return it;
    it.kind = SourceItem::Kind::kFrame;
    it.frame = sc_.frames[i_++];  // shares the pixels (read-only)
    const int64_t t0 = sc_.frames.front().utime;
    it.frame.utime = t0 + static_cast<int64_t>(std::llround((it.frame.utime - t0) * stretch_));
    return it;
  }
  CameraIntrinsics camera() const override { return sc_.cam; }
  std::string describe() const override { return "memory:" + sc_.name; }

 private:
  const Scenario& sc_;
  double stretch_;
  size_t i_ = 0;
};

// --------------------------------------------------------------------------------- settings

struct Settings {
  std::string data;
  int reps = 3;
  VoParams params;
  std::string params_name = kDefaultParams;
  OnlineTunerOptions online;
  int cv_threads = -1;
  bool verbose = false;
};

// ------------------------------------------------------------------------------- floor study

void studyFloor(const Settings& st, const std::vector<Scenario>& scs) {
  std::cout << "\n== floor: live VO ms/frame, detect at tau_A vs detect at floor " << st.online.tau_lo
            << " + select by response (params " << st.params_name << ", tau_a " << st.params.tau_a << ")\n";
  for (const Scenario& sc : scs) {
    std::vector<double> ratio_med, ms_plain, ms_floor, kp_plain, kp_floor;
    for (int rep = 0; rep < st.reps; ++rep) {
      Odometry plain(sc.cam, st.params), floor(sc.cam, withDetectionFloor(st.params, st.online));
      std::vector<double> ratios, a_ms, b_ms;
      double ka = 0, kb = 0;
      for (size_t i = 0; i < sc.frames.size(); ++i) {
        double ta, tb;
        // Alternate the order so that cache warmth and load drift favour neither.
        if ((i + rep) % 2 == 0) {
          auto t = Clock::now();
          FrameResult ra = plain.process(sc.frames[i]);
          ta = msSince(t);
          t = Clock::now();
          FrameResult rb = floor.process(sc.frames[i]);
          tb = msSince(t);
          ka += ra.n_with_depth;
          kb += floor.lastDetection() ? floor.lastDetection()->size() : 0;
        } else {
          auto t = Clock::now();
          FrameResult rb = floor.process(sc.frames[i]);
          tb = msSince(t);
          t = Clock::now();
          FrameResult ra = plain.process(sc.frames[i]);
          ta = msSince(t);
          ka += ra.n_with_depth;
          kb += floor.lastDetection() ? floor.lastDetection()->size() : 0;
        }
        ratios.push_back(tb / ta);
        a_ms.push_back(ta);
        b_ms.push_back(tb);
      }
      ratio_med.push_back(median(ratios));
      ms_plain.push_back(median(a_ms));
      ms_floor.push_back(median(b_ms));
      kp_plain.push_back(ka / sc.frames.size());
      kp_floor.push_back(kb / sc.frames.size());
    }
    std::cout << "  " << std::left << std::setw(22) << sc.name << std::right << " ms/frame plain " << spread(ms_plain)
              << ", with floor " << spread(ms_floor) << ", ratio (median of per-frame ratios) " << spread(ratio_med)
              << "; keypoints with depth " << std::setprecision(4) << median(kp_plain) << " -> floor set "
              << median(kp_floor) << "  (" << st.reps << " reps, " << sc.frames.size() << " frames)\n";
  }
}

// ---------------------------------------------------------------------------- cvthreads study
// What giving the tuner a core costs the VO: ms/frame of the live VO (floor on, no tuner) with
// OpenCV at one thread vs OpenCV's default, frame by frame, the order alternating.
void studyCvThreads(const Settings& st, const std::vector<Scenario>& scs) {
  const int dflt = cv::getNumberOfCPUs();
  std::cout << "\n== cvthreads: live VO ms/frame (floor on, no tuner) with 1 OpenCV thread vs " << dflt
            << " (params " << st.params_name << ")\n";
  const int before = cv::getNumThreads();
  for (const Scenario& sc : scs) {
    std::vector<double> ratio_med, ms_one, ms_all, p99_one, p99_all;
    for (int rep = 0; rep < st.reps; ++rep) {
      Odometry one(sc.cam, withDetectionFloor(st.params, st.online)), all(sc.cam, withDetectionFloor(st.params, st.online));
      std::vector<double> ratios, a_ms, b_ms;
      for (size_t i = 0; i < sc.frames.size(); ++i) {
        double ta = 0, tb = 0;
        for (int k = 0; k < 2; ++k) {
          const bool first_one = (i + rep) % 2 == 0;
          const bool run_one = (k == 0) == first_one;
          cv::setNumThreads(run_one ? 1 : dflt);
          const auto t = Clock::now();
          (run_one ? one : all).process(sc.frames[i]);
          (run_one ? ta : tb) = msSince(t);
        }
        ratios.push_back(ta / tb);
        a_ms.push_back(ta);
        b_ms.push_back(tb);
      }
      ratio_med.push_back(median(ratios));
      ms_one.push_back(median(a_ms));
      ms_all.push_back(median(b_ms));
      p99_one.push_back(quant(a_ms, 0.99));
      p99_all.push_back(quant(b_ms, 0.99));
    }
    std::cout << "  " << std::left << std::setw(22) << sc.name << std::right << " median ms/frame 1 thread " << spread(ms_one)
              << ", " << dflt << " threads " << spread(ms_all) << ", ratio (median of per-frame ratios) " << spread(ratio_med)
              << "; p99 " << spread(p99_one) << " vs " << spread(p99_all) << "  (" << st.reps << " reps)\n";
  }
  cv::setNumThreads(before);
}

// -------------------------------------------------------------------------------- knob study

std::vector<WindowFrame> windowFrames(const Scenario& sc, int from, int to, const VoParams& live, bool keep_raw) {
  std::vector<WindowFrame> w;
  Odometry vo(sc.cam, live);
  for (int i = from; i < to; ++i) {
    const FrameResult r = vo.process(sc.frames[i]);
    WindowFrame f;
    f.seq = r.seq;
    f.utime = r.utime;
    f.detection = vo.lastDetection();
    f.akaze = akazeKey(live);
    if (keep_raw) f.frame = std::make_shared<const Frame>(sc.frames[i]);
    f.status = r.status;
    f.survivors = r.survivors();
    if (f.detection) w.push_back(std::move(f));
  }
  return w;
}

void studyKnob(const Settings& st, const std::vector<Scenario>& scs) {
  const int W = st.online.window;
  std::cout << "\n== knob: mean survivors of both RANSAC loops over " << W
            << "-frame windows of the hard segment, per AKAZE knob value (params " << st.params_name
            << "; others at their defaults)\n";
  const std::vector<double> taus{st.online.tau_lo, 1e-3, st.params.tau_a};
  for (const Scenario& sc : scs) {
    const int from = sc.hard_from >= 0 ? sc.hard_from : 0;
    const int to = sc.hard_to >= 0 ? sc.hard_to : static_cast<int>(sc.frames.size());
    std::cout << std::setprecision(3) << "  " << sc.name << " frames " << from << ".." << to - 1 << "  (columns: tau_a = ";
    for (double t : taus) std::cout << t << " ";
    std::cout << "; detect ms/frame)\n";
    const VoParams live = withDetectionFloor(st.params, st.online);
    std::vector<std::vector<WindowFrame>> windows;
    for (int a = from; a + W <= to; a += W) windows.push_back(windowFrames(sc, a, a + W, live, true));
    struct Row {
      std::string knob;
      int value;
    };
    std::vector<Row> rows;
    for (int v = 1; v <= 8; ++v) rows.push_back({"akaze_sublevels", v});
    for (int v = 0; v <= 3; ++v) rows.push_back({"akaze_diffusivity", v});
    for (int v = 1; v <= 6; ++v) rows.push_back({"akaze_octaves", v});
    for (const Row& row : rows) {
      std::vector<double> surv(taus.size(), 0);
      double det_ms = 0;
      int det_n = 0;
      for (const auto& w : windows) {
        WindowEvaluator ev(w, sc.cam, st.online.fitness);
        VoParams p = live;
        setParam(p, *findParam(row.knob), row.value);
        for (size_t k = 0; k < taus.size(); ++k) {
          p.tau_a = std::max(taus[k], ev.floorTau());
          surv[k] += ev.score(p).mean_survivors / windows.size();
        }
        const auto s = ev.stats();
        det_ms += s.detect_ms;
        det_n += s.detections;
      }
      std::cout << "    " << std::left << std::setw(18) << row.knob << std::right << std::setw(2) << row.value;
      for (double v : surv) std::cout << std::setw(9) << std::fixed << std::setprecision(1) << v;
      if (det_n > 0) std::cout << "   " << std::setprecision(1) << det_ms / det_n << " ms";
      else std::cout << "   (live setting)";
      std::cout << std::defaultfloat << "\n";
    }
  }
}

// ------------------------------------------------------------------------------- sweep study

// Survivors in the hard segment for fixed tau_A values (plain odometry over the whole sequence).
void studySweep(const Settings& st, const std::vector<Scenario>& scs) {
  std::cout << "\n== sweep: mean survivors per frame in the hard segment (and over all frames) for fixed tau_a, params "
            << st.params_name << "\n";
  for (const Scenario& sc : scs) {
    const int from = sc.hard_from >= 0 ? sc.hard_from : 0;
    const int to = sc.hard_to >= 0 ? sc.hard_to : static_cast<int>(sc.frames.size());
    std::cout << "  " << sc.name << " (hard " << from << ".." << to - 1 << "):";
    for (double tau : {5e-5, 1e-4, 2e-4, 3e-4, 5e-4, 1e-3, st.params.tau_a, 2e-3}) {
      VoParams p = st.params;
      p.tau_a = tau;
      Odometry vo(sc.cam, p);
      double hard = 0, all = 0;
      int nh = 0, below = 0;
      for (int i = 0; i < static_cast<int>(sc.frames.size()); ++i) {
        const FrameResult r = vo.process(sc.frames[i]);
        all += r.survivors();
        if (i >= from && i < to) {
          hard += r.survivors();
          ++nh;
          below += r.survivors() < st.online.trigger_survivors;
        }
      }
      std::cout << "  " << tau << ": " << std::fixed << std::setprecision(0) << hard / std::max(1, nh) << " ("
                << all / sc.frames.size() << "; " << below << " below)" << std::defaultfloat;
    }
    std::cout << "\n";
  }
}

// -------------------------------------------------------------------------------- cost study

void studyCost(const Settings& st, const std::vector<Scenario>& scs) {
  const int W = st.online.window;
  std::cout << "\n== cost: pieces of a job on " << W << "-frame windows (single thread; params " << st.params_name << ")\n";
  for (const Scenario& sc : scs) {
    const VoParams live = withDetectionFloor(st.params, st.online);
    std::vector<double> cold, warm, tables, redetect;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(std::log10(st.online.tau_lo), std::log10(st.online.tau_hi));
    const int n = static_cast<int>(sc.frames.size());
    for (int a = 0; a + W <= n; a += W) {
      const auto w = windowFrames(sc, a, a + W, live, true);
      if (static_cast<int>(w.size()) < 2) continue;
      WindowEvaluator ev(w, sc.cam, st.online.fitness);
      auto t = Clock::now();
      ev.score(live);
      cold.push_back(msSince(t));
      tables.push_back(ev.stats().tables_ms);
      for (int k = 0; k < 10; ++k) {
        VoParams p = live;
        p.tau_a = std::max(ev.floorTau(), std::pow(10.0, u(rng)));
        t = Clock::now();
        ev.score(p);
        warm.push_back(msSince(t));
      }
      VoParams p = live;
      p.akaze_sublevels = live.akaze_sublevels == 4 ? 5 : 4;
      t = Clock::now();
      ev.score(p);
      redetect.push_back(ev.stats().detect_ms / std::max(1, ev.stats().detections));
    }
    const double budget = st.online.budget_ms;
    std::cout << "  " << std::left << std::setw(22) << sc.name << std::right << " cold (params in force, builds tables) "
              << spread(cold) << " ms, of which tables " << spread(tables) << " ms; warm candidate " << spread(warm)
              << " ms (p90 " << std::setprecision(3) << quant(warm, 0.9) << "); re-detection " << spread(redetect)
              << " ms/frame => one new knob value costs " << std::setprecision(3) << W * median(redetect)
              << " ms per window; a " << budget << " ms budget holds about "
              << static_cast<int>((budget - median(cold)) / median(warm)) << " warm candidates (single thread)\n";
  }
}

// ------------------------------------------------------------------------------ online study

struct FrameRec {
  uint64_t seq = 0;
  VoStatus status = VoStatus::kFirstFrame;
  int survivors = 0;
  int version = 0;
  double process_ms = 0;
  Clock::time_point end;
};

struct RunOut {
  Trajectory est;
  std::vector<FrameRec> frames;
  std::vector<JobRecord> jobs;
  OnlineTuner::Counters counters;
  RunSummary summary;
  std::vector<double> hook_ms;
};

Clock::duration fromMs(double ms) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(ms));
}

// Wall-clock spans: a frame's processing, a job from its trigger to its end.
struct Span {
  Clock::time_point from, to;
};
Span frameSpan(const FrameRec& f) { return {f.end - fromMs(f.process_ms), f.end}; }
Span jobSpan(const JobRecord& j) { return {j.trigger_time, j.trigger_time + fromMs(j.duration_ms)}; }
bool insideAJob(const Span& s, const std::vector<JobRecord>& jobs) {
  for (const auto& j : jobs)
    if (s.from >= jobSpan(j).from && s.to <= jobSpan(j).to) return true;
  return false;
}
bool overlapsAJob(const Span& s, const std::vector<JobRecord>& jobs) {
  for (const auto& j : jobs)
    if (s.from < jobSpan(j).to && s.to > jobSpan(j).from) return true;
  return false;
}

class RecordSink : public Sink {
 public:
  explicit RecordSink(RunOut& out) : out_(out) {}
  void onFrame(const FrameResult& r, const RunCounters&) override {
    FrameRec f;
    f.seq = r.seq;
    f.status = r.status;
    f.survivors = r.survivors();
    f.version = r.params_version;
    f.process_ms = r.times.total;
    f.end = Clock::now();
    out_.frames.push_back(f);
    out_.est.push_back({1e-6 * static_cast<double>(r.utime), r.T_world_cur});
  }

 private:
  RunOut& out_;
};

RunOut runOnce(const Scenario& sc, const Settings& st, bool online, bool paced, double stretch,
               const OnlineTunerOptions* override_opt = nullptr) {
  RunOut out;
  RuntimeOptions ro;
  ro.realtime = paced;
  ro.queue_capacity = 4;
  const VoParams live = (online || override_opt) ? withDetectionFloor(st.params, st.online) : st.params;
  Runtime rt(std::make_unique<MemorySource>(sc, stretch), sc.cam, live, ro);
  std::shared_ptr<OnlineTuner> tuner;
  OnlineTunerOptions o = override_opt ? *override_opt : st.online;
  if (o.fitness.kind == WindowFitness::kRpe) o.fitness.ground_truth = sc.gt;
  if (online) tuner = attachOnlineTuner(rt, st.params, o);
  rt.addSink(std::make_shared<RecordSink>(out));
  out.summary = rt.run();
  if (tuner) {
    tuner->shutdown();
    out.jobs = tuner->jobs();
    out.counters = tuner->counters();
  }
  for (const auto& v : out.summary.vo_timing) out.hook_ms.push_back(v.hooks_ms);
  return out;
}

// Translational RPE RMSE between consecutive frames (all pairs), metres: local accuracy, which
// the ATE (one alignment over the whole run) mixes with drift accumulated anywhere.
double rpe1Of(const Scenario& sc, const Trajectory& est) {
  if (sc.gt.empty()) return std::nan("");
  try {
    return computeRpeFrames(sc.gt, est, 1, 0.02, true).trans_rmse_m;
  } catch (const std::exception&) {
    return std::nan("");
  }
}

double ateOf(const Scenario& sc, const Trajectory& est) {
  if (sc.gt.empty()) return std::nan("");
  try {
    return computeAte(sc.gt, est).rmse_m;
  } catch (const std::exception&) {
    return std::nan("");
  }
}

void studyOnline(const Settings& st, const std::vector<Scenario>& scs) {
  std::cout << "\n== online: replay as fast as the VO goes (every frame processed), params " << st.params_name
            << ", trigger < " << st.online.trigger_survivors << ", window " << st.online.window << ", budget "
            << st.online.budget_ms << " ms, " << st.online.threads << " tuner thread(s), " << st.online.particles
            << " particles x " << st.online.iterations << " iterations, knob " << toString(st.online.knob) << ", fitness "
            << toString(st.online.fitness.kind) << ", nice " << st.online.nice << ", apply early " << st.online.apply_early
            << ", passed frames " << st.online.passed_frames << "\n";
  for (const Scenario& sc : scs) {
    std::vector<double> ate_off, ate_on, surv_off, surv_on, low_off, low_on, t_applied, lat_ratio, lat_busy, lat_idle,
        hook_p99, jobs_n, applied_n, trig_n;
    std::vector<double> tau_final, ate_ratio, ate_floor, restore_n, pooled_busy, pooled_paired, rpe_off, rpe_on;
    for (int rep = 0; rep < st.reps; ++rep) {
      // Repetition k runs both with VO seed k + 1: the spread over repetitions includes the
      // RANSAC seed's effect, the pair within a repetition differs only by the tuner.
      Settings sr = st;
      sr.params.seed = st.params.seed + static_cast<uint64_t>(rep);
      RunOut off, on;
      if (rep % 2 == 0) {
        off = runOnce(sc, sr, false, false, 1.0);
        on = runOnce(sc, sr, true, false, 1.0);
      } else {
        on = runOnce(sc, sr, true, false, 1.0);
        off = runOnce(sc, sr, false, false, 1.0);
      }
      // The detection floor alone (no tuner): what enabling the tuner costs in accuracy when it
      // never triggers (selection by response equals a fresh detection only up to AKAZE's NMS).
      OnlineTunerOptions never = st.online;
      never.trigger_survivors = 1;
      never.restore = false;
      const RunOut floor_run = runOnce(sc, sr, false, false, 1.0, &never);
      ate_floor.push_back(ateOf(sc, floor_run.est));
      if (st.verbose && rep == 0) {
        std::cout << "    per frame (seq: survivors without / with @version):";
        for (size_t i = 0; i < on.frames.size() && i < off.frames.size(); ++i)
          std::cout << (i % 10 == 0 ? "\n     " : "") << " " << on.frames[i].seq << ":" << off.frames[i].survivors << "/"
                    << on.frames[i].survivors << "@" << on.frames[i].version;
        std::cout << "\n";
      }
      if (st.verbose) {
        for (const auto& j : on.jobs)
          std::cout << "    job " << j.job_id << (j.restore ? " (restore check)" : "") << " trigger " << j.trigger_seq << " window " << j.window_first_seq << ".."
                    << j.window_last_seq << " evals " << j.evaluations << " skipped " << j.skipped << " before-eval "
                    << j.before_eval_ms << " ms, fitness " << j.fitness_before << " -> " << j.fitness_after << ", survivors "
                    << j.survivors_before << " -> " << j.survivors_after << ", tau " << j.theta_old.tau_a << " -> "
                    << j.theta_new.tau_a << ", " << j.duration_ms << " ms, applied " << j.applied << " at "
                    << j.trigger_to_applied_ms << " ms: " << j.message << "\n";
      }
      rpe_off.push_back(rpe1Of(sc, off.est));
      rpe_on.push_back(rpe1Of(sc, on.est));
      ate_off.push_back(ateOf(sc, off.est));
      ate_on.push_back(ateOf(sc, on.est));
      ate_ratio.push_back(ate_on.back() / ate_off.back());
      trig_n.push_back(on.counters.triggers);
      restore_n.push_back(on.counters.restore_checks);
      jobs_n.push_back(on.counters.launched);
      applied_n.push_back(on.counters.applied);
      for (const auto& j : on.jobs)
        if (j.trigger_to_applied_ms >= 0) t_applied.push_back(j.trigger_to_applied_ms);
      // Survivors after the first trigger, same frames in both runs.
      const uint64_t first = on.jobs.empty() ? UINT64_MAX : on.jobs.front().trigger_seq;
      std::vector<double> so, sn;
      int lo = 0, ln = 0;
      for (size_t i = 0; i < on.frames.size() && i < off.frames.size(); ++i) {
        if (on.frames[i].seq <= first || on.frames[i].status == VoStatus::kFirstFrame) continue;
        so.push_back(off.frames[i].survivors);
        sn.push_back(on.frames[i].survivors);
        lo += off.frames[i].survivors < st.online.trigger_survivors;
        ln += on.frames[i].survivors < st.online.trigger_survivors;
      }
      if (!so.empty()) {
        surv_off.push_back(mean(so));
        surv_on.push_back(mean(sn));
        low_off.push_back(lo);
        low_on.push_back(ln);
      }
      // Latency while a job runs, paired: frames entirely inside a job that still run the
      // off-line parameters (the first version) against the same frames (same seq, same
      // parameters, same detection floor) of the floor-only run, which has no tuner. Comparing
      // with other ("idle") frames of the same run would compare different frame contents.
      std::map<uint64_t, double> floor_ms;
      for (const auto& f : floor_run.frames) floor_ms[f.seq] = f.process_ms;
      const int v0 = on.frames.empty() ? 0 : on.frames.front().version;
      std::vector<double> busy, paired;
      for (const auto& f : on.frames) {
        if (f.version != v0 || !floor_ms.count(f.seq) || !insideAJob(frameSpan(f), on.jobs)) continue;
        busy.push_back(f.process_ms);
        paired.push_back(floor_ms[f.seq]);
      }
      pooled_busy.insert(pooled_busy.end(), busy.begin(), busy.end());
      pooled_paired.insert(pooled_paired.end(), paired.begin(), paired.end());
      if (busy.size() >= 3) {
        lat_busy.push_back(quant(busy, 0.99));
        lat_idle.push_back(quant(paired, 0.99));
        lat_ratio.push_back(quant(busy, 0.99) / quant(paired, 0.99));
      }
      hook_p99.push_back(quant(on.hook_ms, 0.99));
      if (!on.frames.empty()) {
        const auto v = on.frames.back().version;
        (void)v;
      }
      if (!on.jobs.empty()) {
        double tau = st.params.tau_a;
        for (const auto& j : on.jobs)
          if (j.applied) tau = j.theta_new.tau_a;
        tau_final.push_back(tau);
      }
    }
    std::cout << "  " << sc.name << " (" << sc.frames.size() << " frames";
    if (sc.hard_from >= 0) std::cout << ", degraded " << sc.hard_from << ".." << sc.hard_to - 1;
    std::cout << "), " << st.reps << " reps, median [min..max]:\n";
    std::cout << "    triggers " << spread(trig_n) << ", jobs " << spread(jobs_n) << " (of which restore checks "
              << spread(restore_n) << "), applied " << spread(applied_n)
              << "; last applied tau_a " << spread(tau_final) << "\n";
    std::cout << "    trigger to applied: median " << std::setprecision(4) << median(t_applied) << " ms, max "
              << quant(t_applied, 1) << " ms over " << t_applied.size() << " jobs (budget " << st.online.budget_ms << " ms)\n";
    std::cout << "    survivors after the first trigger (mean per frame): without " << spread(surv_off) << ", with "
              << spread(surv_on) << "; frames below the trigger: without " << spread(low_off) << ", with "
              << spread(low_on) << "\n";
    std::cout << "    RPE 1 frame trans rmse m: without " << spread(rpe_off, 4) << ", with the tuner " << spread(rpe_on, 4) << "\n";
    std::cout << "    ATE rmse m: without " << spread(ate_off, 4) << ", detection floor only " << spread(ate_floor, 4)
              << ", with the tuner " << spread(ate_on, 4)
              << "; with/without per repetition " << spread(ate_ratio) << "\n";
    std::cout << "    VO latency p99 ms over the frames inside a job (off-line parameters): with the job " << spread(lat_busy)
              << ", same frames without a tuner " << spread(lat_idle) << ", ratio " << spread(lat_ratio) << " ("
              << lat_ratio.size() << " reps with >= 3 such frames); pooled over all reps: " << pooled_busy.size() << " frames, p99 "
              << (pooled_busy.empty() ? std::nan("") : quant(pooled_busy, 0.99)) << " vs "
              << (pooled_paired.empty() ? std::nan("") : quant(pooled_paired, 0.99)) << " ms, ratio "
              << (pooled_busy.empty() ? std::nan("") : quant(pooled_busy, 0.99) / quant(pooled_paired, 0.99)) << "; hook p99 "
              << spread(hook_p99, 2) << " ms\n";
  }
}

// Interference: every frame triggers, cooldown 0, nothing applied (dry run), so jobs run back to
// back on unchanged parameters; the same frames with the same parameters (floor on) and no tuner
// are the reference. Frames are paired by seq.
void studyLatency(const Settings& st, const std::vector<Scenario>& scs) {
  std::cout << "\n== latency: VO ms/frame with jobs running back to back (dry run: every frame triggers, cooldown 0,\n"
               "   nothing applied) vs the same frames and parameters without the tuner; replay as fast as the VO goes\n";
  for (const Scenario& sc : scs) {
    std::vector<double> p99_ratio, med_ratio, p99_on, p99_off, busy_frac, hook_med, hook_max, hook_cpu_mean, hook_cpu_max,
        jobs;
    for (int rep = 0; rep < st.reps; ++rep) {
      OnlineTunerOptions o = st.online;
      o.trigger_survivors = 100000;  // the table's top: every tracked frame triggers
      o.cooldown_s = 0;
      o.apply = false;
      // Alternate which run goes first, so that load drift favours neither.
      RunOut off, on;
      if (rep % 2 == 0) {
        off = runOnce(sc, st, false, false, 1.0, &o);  // floor on, no tuner
        on = runOnce(sc, st, true, false, 1.0, &o);
      } else {
        on = runOnce(sc, st, true, false, 1.0, &o);
        off = runOnce(sc, st, false, false, 1.0, &o);
      }
      std::vector<double> a, b;
      int in_job = 0;
      for (size_t i = 0; i < on.frames.size() && i < off.frames.size(); ++i) {
        b.push_back(on.frames[i].process_ms);
        a.push_back(off.frames[i].process_ms);
        in_job += overlapsAJob(frameSpan(on.frames[i]), on.jobs) ? 1 : 0;
      }
      p99_on.push_back(quant(b, 0.99));
      p99_off.push_back(quant(a, 0.99));
      p99_ratio.push_back(quant(b, 0.99) / quant(a, 0.99));
      med_ratio.push_back(median(b) / median(a));
      busy_frac.push_back(static_cast<double>(in_job) / std::max<size_t>(1, b.size()));
      hook_med.push_back(median(on.hook_ms));
      hook_max.push_back(quant(on.hook_ms, 1));
      hook_cpu_mean.push_back(on.counters.hook_total_cpu_ms / std::max<uint64_t>(1, on.counters.frames));
      hook_cpu_max.push_back(on.counters.hook_max_cpu_ms);
      jobs.push_back(on.counters.launched);
    }
    std::cout << "  " << std::left << std::setw(22) << sc.name << std::right << " p99 with jobs " << spread(p99_on)
              << " ms, without " << spread(p99_off) << " ms, ratio " << spread(p99_ratio) << "; median ratio "
              << spread(med_ratio) << "; frames overlapping a job " << spread(busy_frac, 2) << " (" << spread(jobs)
              << " jobs)\n    hooks (wall) median " << spread(hook_med, 2) << " ms, max " << spread(hook_max, 2)
              << " ms; tuner hook CPU time mean " << spread(hook_cpu_mean, 2) << " ms, max " << spread(hook_cpu_max, 2)
              << " ms\n";
  }
}

void studyPaced(const Settings& st, const std::vector<Scenario>& scs) {
  std::cout << "\n== paced replay: dropped frames with and without the tuner (utimes stretched so that the frame\n"
               "   interval is 1.5x this machine's median VO frame time, queue 4, drop-oldest)\n";
  for (const Scenario& sc : scs) {
    std::vector<double> drop_off, drop_on, jobs;
    double interval_ms = 0;
    for (int rep = 0; rep < st.reps; ++rep) {
      const RunOut probe = runOnce(sc, st, false, false, 1.0);
      std::vector<double> ms;
      for (const auto& f : probe.frames) ms.push_back(f.process_ms);
      const double dt_ms = (sc.frames.back().utime - sc.frames.front().utime) * 1e-3 / std::max<size_t>(1, sc.frames.size() - 1);
      const double stretch = std::max(1.0, 1.5 * median(ms) / dt_ms);
      interval_ms = dt_ms * stretch;
      const RunOut off = runOnce(sc, st, false, true, stretch);
      const RunOut on = runOnce(sc, st, true, true, stretch);
      drop_off.push_back(off.summary.counters.dropped);
      drop_on.push_back(on.summary.counters.dropped);
      if (st.verbose) {
        // Where the tuner run lost frames: seq gaps, with the version in force and whether a job ran.
        for (size_t i = 1; i < on.frames.size(); ++i) {
          if (on.frames[i].seq == on.frames[i - 1].seq + 1) continue;
          // The gap: from the end of the last frame processed to the start of the next.
          const bool in_job = overlapsAJob({on.frames[i - 1].end, frameSpan(on.frames[i]).from}, on.jobs);
          std::cout << "    rep " << rep << ": dropped seq " << on.frames[i - 1].seq + 1 << ".." << on.frames[i].seq - 1
                    << " (version " << on.frames[i - 1].version << ", previous frame " << on.frames[i - 1].process_ms
                    << " ms, " << (in_job ? "during a job" : "no job running") << ")\n";
        }
      }
      jobs.push_back(on.counters.launched);
    }
    std::cout << "  " << std::left << std::setw(22) << sc.name << std::right << " interval " << std::setprecision(3)
              << interval_ms << " ms: dropped without " << spread(drop_off) << ", with " << spread(drop_on) << " (jobs "
              << spread(jobs) << ")\n";
  }
}

// Writes a scenario as a TUM folder (rgb/, depth/, rgb.txt, depth.txt, associations.txt,
// groundtruth.txt), e.g. a degraded one for `rgbdvo run --online --source tum:DIR`.
void writeTumFolder(const Scenario& sc, const std::string& dir) {
  fs::create_directories(fs::path(dir) / "rgb");
  fs::create_directories(fs::path(dir) / "depth");
  std::ofstream rgb(fs::path(dir) / "rgb.txt"), depth(fs::path(dir) / "depth.txt"), assoc(fs::path(dir) / "associations.txt");
  rgb << "# color images\n# " << sc.name << " written by bench_online\n# timestamp filename\n";
  depth << "# depth maps\n# " << sc.name << " written by bench_online\n# timestamp filename\n";
  for (const Frame& f : sc.frames) {
    std::ostringstream t;
    t << std::fixed << std::setprecision(6) << 1e-6 * static_cast<double>(f.utime);
    const std::string r = "rgb/" + t.str() + ".png", d = "depth/" + t.str() + ".png";
    if (!cv::imwrite((fs::path(dir) / r).string(), f.rgb) || !cv::imwrite((fs::path(dir) / d).string(), f.depth))
      throw std::runtime_error(dir + ": cannot write " + r);
    rgb << t.str() << " " << r << "\n";
    depth << t.str() << " " << d << "\n";
    assoc << t.str() << " " << r << " " << t.str() << " " << d << "\n";
  }
  writeTumTrajectory((fs::path(dir) / "groundtruth.txt").string(), sc.gt);
  std::cout << "wrote " << sc.frames.size() << " frames of " << sc.name << " to " << dir << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<std::string> args(argv + 1, argv + argc);
    if (cli::wantsHelp(args)) {
      std::cout << "usage: bench_online [--data DIR] [--study floor,cvthreads,knob,cost,online,latency,paced] [--reps N]\n"
                   "  [--scenarios LIST] [--params P] [--threads N] [--budget-ms MS] [--knob K] [--fitness self|rpe]\n"
                   "  [--trigger N] [--cooldown-s S] [--nice N] [--window N] [--particles N] [--iterations N] [--apply-early 0|1] [--passed-frames N] [--tuner-cpu N (-1 = not pinned)]\n"
                   "  [--tau-lo T] [--tau-hi T] [--dark-gain G] [--dark-blur S] [--dark-from I] [--dark-to I] [--cv-threads N (0 = OpenCV default, as rgbdvo run --online)]\n"
                   "  [--verbose] [--write-tum DIR (writes the one scenario as a TUM folder and exits)]\n";
      return 0;
    }
    cli::Args a(args, {"verbose"}, {"data", "study", "reps", "scenarios", "params", "threads", "budget-ms", "knob", "fitness",
                           "trigger", "cooldown-s", "nice", "window", "particles", "iterations", "tau-lo", "tau-hi",
                           "dark-gain", "dark-blur", "dark-from", "dark-to", "cv-threads", "seed", "write-tum", "apply-early", "passed-frames", "tuner-cpu"});
    Settings st;
    st.data = a.get("data", std::getenv("RGBDVO_DATA") ? std::getenv("RGBDVO_DATA") : "../shared/data");
    st.reps = static_cast<int>(a.getInt("reps", 3, 1, 1000));
    st.params_name = a.get("params", kDefaultParams);
    st.params = namedParams(st.params_name);
    st.online.threads = static_cast<int>(a.getInt("threads", 1, 1, 64));
    st.online.budget_ms = a.getDouble("budget-ms", 1000);
    st.online.knob = parseSecondKnob(a.get("knob", "none"));
    st.online.fitness.kind = parseWindowFitness(a.get("fitness", "self"));
    st.online.trigger_survivors = static_cast<int>(a.getInt("trigger", 50, 1, 100000));
    st.online.cooldown_s = a.getDouble("cooldown-s", 2.0);
    st.online.nice = static_cast<int>(a.getInt("nice", st.online.nice, -20, 19));
    st.online.window = static_cast<int>(a.getInt("window", 10));
    st.online.particles = static_cast<int>(a.getInt("particles", st.online.particles));
    st.online.iterations = static_cast<int>(a.getInt("iterations", st.online.iterations));
    st.online.apply_early = a.getInt("apply-early", st.online.apply_early ? 1 : 0) != 0;
    st.online.passed_frames = a.getInt("passed-frames", st.online.passed_frames);
    st.online.cpu = static_cast<int>(a.getInt("tuner-cpu", st.online.cpu));
    st.online.tau_lo = a.getDouble("tau-lo", st.online.tau_lo);
    st.online.tau_hi = a.getDouble("tau-hi", st.online.tau_hi);
    st.online.seed = static_cast<uint64_t>(a.getInt("seed", 1));
    st.online.min_window = std::min(st.online.min_window, st.online.window);
    st.online.restore_frames = std::min(st.online.restore_frames, st.online.window);
    st.verbose = a.flag("verbose");
    st.cv_threads = static_cast<int>(a.getInt("cv-threads", 0));  // as rgbdvo run --online (online_tuner.opencv_threads)
    if (st.cv_threads > 0) cv::setNumThreads(st.cv_threads);
    DarkOptions dark;
    dark.gain = a.getDouble("dark-gain", dark.gain);
    dark.blur = a.getDouble("dark-blur", dark.blur);
    dark.from = static_cast<int>(a.getInt("dark-from", dark.from));
    dark.to = static_cast<int>(a.getInt("dark-to", dark.to));
    if (st.online.fitness.kind == WindowFitness::kRpe) {
      // validate() needs a trajectory; each scenario's own is put in at run time.
      st.online.fitness.ground_truth = Trajectory(3);
    }
    if (std::string e = st.online.validate(); !e.empty()) throw cli::UsageError(e);

    std::string studies = a.get("study", "floor,cvthreads,knob,cost,online,latency,paced");
    auto wants = [&](const std::string& s) { return ("," + studies + ",").find("," + s + ",") != std::string::npos; };
    auto load = [&](const std::string& list) {
      std::vector<Scenario> v;
      std::stringstream ss(list);
      std::string name;
      while (std::getline(ss, name, ','))
        if (!name.empty()) v.push_back(loadScenario(name, st.data, dark));
      return v;
    };
    std::cout << "bench_online: " << cv::getNumThreads() << " OpenCV threads, " << std::thread::hardware_concurrency()
              << " hardware threads; data " << st.data << "\n";
    const std::string def = "tum_fr1_rpy,tum_fr1_rpy-dark,tum_fr1_xyz";
    const std::vector<Scenario> scs = load(a.get("scenarios", def));
    if (a.has("write-tum")) {
      if (scs.size() != 1) throw cli::UsageError("--write-tum DIR takes exactly one scenario");
      writeTumFolder(scs.front(), a.get("write-tum"));
      return 0;
    }
    if (wants("floor")) studyFloor(st, scs);
    if (wants("cvthreads")) studyCvThreads(st, scs);
    if (wants("knob")) {
      std::vector<Scenario> hard;
      for (const auto& s : scs)
        if (s.hard_from >= 0 || s.name.find("low-texture") != std::string::npos) hard.push_back(s);
      studyKnob(st, hard.empty() ? scs : hard);
    }
    if (wants("sweep")) studySweep(st, scs);
    if (wants("cost")) studyCost(st, scs);
    if (wants("online")) studyOnline(st, scs);
    if (wants("latency")) studyLatency(st, scs);
    if (wants("paced")) studyPaced(st, scs);
    return 0;
  } catch (const cli::UsageError& e) {
    std::cerr << "bench_online: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_online: " << e.what() << "\n";
    return 1;
  }
}
