// bench_vo: rgbdvo parameter sets against OpenCV contrib's rgbd odometries (RgbdOdometry,
// ICPOdometry, RgbdICPOdometry) on the same frames: the shared TUM folders and rendered synthetic
// scenarios. Per sequence a markdown table (ATE over RANSAC seeds: median [min-max] and spread,
// RPE over 1 s and 1 frame, failures, keyframes, ms per frame median / p95 / p99, and the ratio of
// the median ms to RgbdOdometry's), then a summary table (method x sequence ATE).
//
// Timing: one pass over the frames feeds every timed run frame by frame (the order rotates per
// frame), so load on the shared machine hits rgbdvo and its peers alike; each process() /
// compute() call is timed, frame decoding is not. The ms figures are those of seed 1 (all seeds
// with --full) and of the peers' single (deterministic) run.
//
// Seeds 2..N reuse seed 1's features (Odometry::lastDetection, then processFeatures), since
// detection does not depend on the RANSAC seed, but only after a self-check: seed 2 also runs
// through process() on the first --check-frames frames (--check: all frames) and must give the
// same poses, statuses and keyframes bit for bit; otherwise (or when a frame's detection is not
// available) the config falls back to process() for every seed. --full always uses process().
//
// Synthetic sequences are rendered once into --synth-cache (default $RGBDVO_SYNTH_CACHE, else
// /work/synth) as TUM folders named SCENARIO-fFRAMES-sSEED, and replayed from there.
#include "config/config.hpp"
#include "core/stopwatch.hpp"
#include "core/metrics.hpp"
#include "core/odometry.hpp"
#include "core/trajectory.hpp"
#include "drivers/frame_source.hpp"
#include "drivers/synth_sequence.hpp"
#include "drivers/synth_source.hpp"
#include "tools/app/cli.hpp"

#ifdef RGBDVO_HAVE_CV_RGBD
#include <opencv2/rgbd.hpp>
#endif
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

const char* kUsage =
    "usage: bench_vo [--sequences LIST] [--configs LIST] [--seeds N] [--data DIR]\n"
    "                [--synth-frames N] [--synth-seed S] [--synth-cache DIR] [--peers LIST]\n"
    "                [--full] [--check] [--check-frames N] [--csv FILE] [--dump-traj DIR] [--render-only]\n"
    "  --sequences LIST  comma list of TUM folder names under --data and synth:SCENARIO\n"
    "                    (default tum_fr1_xyz,tum_fr1_rpy; 'all' = both + synth:textured,\n"
    "                    synth:fast-rotation, synth:robot, synth:low-texture, synth:lighting)\n"
    "  --configs LIST    comma list of named parameter sets (manual, op1, op2, ...) or YAML files;\n"
    "                    the label is the name (the file's stem for a file). Default manual,op2\n"
    "  --seeds N         RANSAC seeds 1..N per config and sequence (default 5)\n"
    "  --data DIR        TUM folders (default $RGBDVO_DATA, else ../shared/data)\n"
    "  --synth-frames N  length of the synthetic sequences (default 900)\n"
    "  --synth-seed S    seed of the rendered frames (default 0)\n"
    "  --synth-cache DIR where rendered sequences are kept (default $RGBDVO_SYNTH_CACHE, else /work/synth)\n"
    "  --peers LIST      rgbd,icp,rgbdicp (default all three) or none\n"
    "  --full            run process() for every seed (no feature reuse)\n"
    "  --check           self-check feature reuse on all frames of seed 2 (default: the first --check-frames)\n"
    "  --check-frames N  frames of the default self-check (default 100)\n"
    "  --csv FILE        one row per run (every seed of every config, every peer)\n"
    "  --dump-traj DIR   each run's estimated trajectory, TUM format: SEQ__LABEL__sSEED.txt, SEQ__PEER.txt\n"
    "  --render-only     render the synthetic sequences of --sequences into --synth-cache (when absent), print their folders, exit\n";

using Clock = std::chrono::steady_clock;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// Nearest-rank percentile (q in (0, 1]).
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size(), std::max<size_t>(k, 1)) - 1];
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::string fileSafe(std::string s) {
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) c = '-';
  return s;
}

std::string loadAvg() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a.empty() ? "?" : a + " " + b + " " + c;
}

// ------------------------------------------------------------------------------------ runs

/// One run's outcome: the trajectory, per-frame times (empty when not timed) and counts.
struct RunResult {
  std::string method;  // config label or peer name
  bool peer = false;
  uint64_t seed = 0;   // 0 for peers
  std::string mode;    // full | cached | peer
  Trajectory est;
  std::vector<double> ms;
  std::vector<int> status;
  std::vector<char> keyframe;
  int failed = 0, keyframes = 0;
  double ate = kNaN, rpe_t = kNaN, rpe_r = kNaN, rpe1_t = kNaN;

  void record(const FrameResult& r) {
    est.push_back({r.utime * 1e-6, r.T_world_cur});
    status.push_back(static_cast<int>(r.status));
    keyframe.push_back(r.is_keyframe ? 1 : 0);
    if (r.status != VoStatus::kSuccess && r.status != VoStatus::kFirstFrame) ++failed;
    if (r.is_keyframe) ++keyframes;
  }
};

void evaluate(const Trajectory& gt, RunResult& r) {
  try {
    r.ate = computeAte(gt, r.est).rmse_m;
  } catch (const std::exception&) {}
  try {
    const RpeResult e = computeRpeSeconds(gt, r.est, 1.0);
    r.rpe_t = e.trans_rmse_m;
    r.rpe_r = e.rot_rmse_deg;
  } catch (const std::exception&) {}
  try {
    r.rpe1_t = computeRpeFrames(gt, r.est, 1).trans_rmse_m;
  } catch (const std::exception&) {}
}

/// Something fed frame by frame in a pass; step() times its own work.
struct Runner {
  virtual ~Runner() = default;
  virtual void step(const Frame& f) = 0;
  RunResult res;
};

/// rgbdvo through Odometry::process. With `cache` set, keeps each frame's features (as
/// process() selected them) for processFeatures runs of other seeds. `limit` >= 0 stops after
/// that many frames (the self-check's prefix).
struct VoRunner : Runner {
  VoRunner(const CameraIntrinsics& cam, const VoParams& p, std::vector<FrameFeatures>* cache, int limit)
      : odo(cam, p), cache(cache), limit(limit) {}
  void step(const Frame& f) override {
    if (limit >= 0 && static_cast<int>(res.est.size()) >= limit) return;
    const auto t0 = Clock::now();
    const FrameResult r = odo.process(f);
    res.ms.push_back(msSince(t0));
    res.record(r);
    if (!cache || !cache_ok) return;
    const std::shared_ptr<const FrameFeatures> d = odo.lastDetection();
    if (!d || d->seq != f.seq) {
      cache_ok = false;
      cache_why = "frame " + std::to_string(f.seq) + " left no detection of its own (lastDetection)";
      cache->clear();
      return;
    }
    // What process() hands to processFeatures: the floor detection filtered at tau_a.
    const VoParams& p = odo.params();
    const bool floor = p.detect_floor_tau > 0 && p.detect_floor_tau < p.tau_a;
    FrameFeatures fe = floor ? selectByResponse(*d, p.tau_a) : *d;
    fe.detect_ms = d->detect_ms;
    fe.depth_ms = d->depth_ms;
    cache->push_back(std::move(fe));
  }
  Odometry odo;
  std::vector<FrameFeatures>* cache;
  int limit;
  bool cache_ok = true;
  std::string cache_why;
};

#ifdef RGBDVO_HAVE_CV_RGBD
/// An OpenCV rgbd odometry, frame to previous frame; the previous frame's OdometryFrame (with
/// its pyramids) is kept, as a streaming user would. A failed frame holds the pose.
struct CvRunner : Runner {
  CvRunner(cv::Ptr<cv::rgbd::Odometry> o, const CameraIntrinsics& cam) : odo(std::move(o)), depth_scale(cam.depth_scale) {}
  void step(const Frame& f) override {
    const auto t0 = Clock::now();
    cv::Mat gray, depth;
    cv::cvtColor(f.rgb, gray, cv::COLOR_BGR2GRAY);
    f.depth.convertTo(depth, CV_32FC1, 1.0 / depth_scale);
    depth.setTo(std::numeric_limits<float>::quiet_NaN(), f.depth == 0);
    cv::Ptr<cv::rgbd::OdometryFrame> cur = cv::rgbd::OdometryFrame::create(gray, depth);
    FrameResult r;
    r.utime = f.utime;
    r.status = VoStatus::kFirstFrame;
    r.T_world_cur = T_world_prev;
    if (prev) {
      cv::Mat Rt;
      // dst_p = Rt * src_p with src = current, dst = previous: Rt = T_prev_cur.
      if (odo->compute(cur, prev, Rt)) {
        Eigen::Matrix4d M;
        cv::cv2eigen(Rt, M);
        r.T_world_cur = T_world_prev * Eigen::Isometry3d(M);
        r.status = VoStatus::kSuccess;
      } else {
        r.status = VoStatus::kRansacFailed;
      }
    }
    res.ms.push_back(msSince(t0));
    res.record(r);
    T_world_prev = r.T_world_cur;
    prev = cur;
  }
  cv::Ptr<cv::rgbd::Odometry> odo;
  cv::Ptr<cv::rgbd::OdometryFrame> prev;
  Eigen::Isometry3d T_world_prev = Eigen::Isometry3d::Identity();
  double depth_scale;
};

std::unique_ptr<Runner> makePeer(const std::string& name, const CameraIntrinsics& cam) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Ptr<cv::rgbd::Odometry> o;
  if (name == "RgbdOdometry") o = cv::rgbd::RgbdOdometry::create(K);
  else if (name == "ICPOdometry") o = cv::rgbd::ICPOdometry::create(K);
  else o = cv::rgbd::RgbdICPOdometry::create(K);
  auto r = std::make_unique<CvRunner>(o, cam);
  r->res.method = name;
  r->res.peer = true;
  r->res.mode = "peer";
  return r;
}
#endif

// ------------------------------------------------------------------------------- sequences

struct Sequence {
  std::string name;  // as given: tum_fr1_xyz or synth:textured
  fs::path dir;      // TUM folder replayed
  CameraIntrinsics cam;
  std::string camera_how;
  Trajectory gt;
  int frames = 0;
};

/// The value of `key: value` in a synth.yaml, or "".
std::string yamlValue(const fs::path& file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + ":", 0) == 0) {
      std::string v = line.substr(key.size() + 1);
      v.erase(0, v.find_first_not_of(' '));
      v = v.substr(0, v.find_first_of(" #"));
      return v;
    }
  return "";
}

/// The cached TUM folder of a scenario, rendered first when absent.
fs::path synthFolder(const std::string& scenario, int frames, uint64_t seed, const fs::path& cache) {
  const fs::path dir = cache / (scenario + "-f" + std::to_string(frames) + "-s" + std::to_string(seed));
  const fs::path meta = dir / "synth.yaml";
  if (fs::exists(dir)) {
    if (yamlValue(meta, "scenario") == scenario && yamlValue(meta, "frames") == std::to_string(frames) &&
        yamlValue(meta, "seed") == std::to_string(seed))
      return dir;
    throw cli::UsageError(dir.string() + ": exists but its synth.yaml does not say scenario " + scenario + ", frames " +
                          std::to_string(frames) + ", seed " + std::to_string(seed) + " (remove it to render again)");
  }
  fs::create_directories(cache);
  const fs::path tmp = cache / (dir.filename().string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  synth::SequenceOptions o;
  o.frames = frames;
  o.seed = seed;
  const auto t0 = Clock::now();
  std::cerr << "[bench_vo] rendering synth:" << scenario << " (" << frames << " frames, seed " << seed << ") into " << dir << "\n";
  synth::Sequence seq(scenario, o);
  synth::writeTumFolder(seq, tmp.string(), [&](int done, int total) {
    if (done % 150 == 0 || done == total) std::cerr << "[bench_vo]   rendered " << done << "/" << total << "\n";
  });
  fs::rename(tmp, dir);
  std::cerr << "[bench_vo]   done in " << static_cast<int>(msSince(t0) / 1000) << " s\n";
  return dir;
}

// --------------------------------------------------------------------------------- tables

struct Config {
  std::string label;
  VoParams params;
};

std::string fmt(double v, int prec = 4) {
  if (std::isnan(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

/// "median [min-max]" of one quantity over runs (just the value when they agree).
std::string rangeText(const std::vector<double>& v, int prec) {
  if (v.empty()) return "-";
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  if (*lo == *hi) return fmt(*lo, prec);
  return fmt(median(v), prec) + " [" + fmt(*lo, prec) + "-" + fmt(*hi, prec) + "]";
}

template <class F>
std::vector<double> collect(const std::vector<RunResult>& runs, F f) {
  std::vector<double> v;
  for (const auto& r : runs) v.push_back(f(r));
  return v;
}

/// Per method of one sequence: its runs (seeds, or the peer's one run) and the timed ones.
struct MethodRows {
  std::string method;
  bool peer = false;
  std::vector<RunResult> runs;
  std::vector<double> timed_ms;  // per-frame ms of the timed run(s), pooled
  std::string note;
};

}  // namespace

int main(int argc, char** argv) {
  try {
    const auto t_start = Clock::now();
    cli::Args args(std::vector<std::string>(argv + 1, argv + argc), {"help", "full", "check", "render-only"},
                   {"data", "sequences", "configs", "seeds", "synth-frames", "synth-seed", "synth-cache", "peers", "check-frames", "csv",
                    "dump-traj"});
    if (args.flag("help")) {
      std::cout << kUsage;
      return 0;
    }
    const char* env_data = std::getenv("RGBDVO_DATA");
    const char* env_cache = std::getenv("RGBDVO_SYNTH_CACHE");
    const std::string data = args.get("data", env_data ? env_data : "../shared/data");
    const fs::path synth_cache = args.get("synth-cache", env_cache ? env_cache : "/work/synth");
    const int seeds = static_cast<int>(args.getInt("seeds", 5));
    const int synth_frames = static_cast<int>(args.getInt("synth-frames", 900));
    const long long synth_seed = args.getInt("synth-seed", 0);
    const int check_frames = args.flag("check") ? -1 : static_cast<int>(args.getInt("check-frames", 100));
    const bool full = args.flag("full");
    if (seeds < 1) throw cli::UsageError("--seeds " + args.get("seeds") + ": expected an integer >= 1");
    if (synth_frames < 31) throw cli::UsageError("--synth-frames " + args.get("synth-frames") + ": expected an integer >= 31 (RPE over 1 s needs more than 30 frames)");
    if (synth_seed < 0) throw cli::UsageError("--synth-seed " + args.get("synth-seed") + ": expected an integer >= 0");
    if (check_frames == 0 || check_frames < -1) throw cli::UsageError("--check-frames " + args.get("check-frames") + ": expected an integer >= 1");

    std::vector<std::string> seq_names = split(args.get("sequences", "tum_fr1_xyz,tum_fr1_rpy"));
    if (seq_names.size() == 1 && seq_names[0] == "all")
      seq_names = {"tum_fr1_xyz", "tum_fr1_rpy", "synth:textured", "synth:fast-rotation", "synth:robot", "synth:low-texture", "synth:lighting"};
    const std::vector<std::string> known_synth = synthScenarioNames();
    for (const auto& s : seq_names)
      if (s.rfind("synth:", 0) == 0 && std::find(known_synth.begin(), known_synth.end(), s.substr(6)) == known_synth.end()) {
        std::string k;
        for (const auto& n : known_synth) k += (k.empty() ? "" : ", ") + n;
        throw cli::UsageError("--sequences: unknown synthetic scenario '" + s + "' (known: " + k + ")");
      }

    if (args.flag("render-only")) {
      for (const auto& s : seq_names)
        if (s.rfind("synth:", 0) == 0)
          std::cout << s << " -> " << synthFolder(s.substr(6), synth_frames, static_cast<uint64_t>(synth_seed), synth_cache).string() << "\n";
      return 0;
    }

    // Parameter sets: a YAML file when the path exists, else a named set of the table.
    std::vector<Config> configs;
    for (const auto& c : split(args.get("configs", "manual,op2"))) {
      Config cfg;
      try {
        if (fs::exists(c)) {
          cfg.params = loadParamsFile(c);
          cfg.label = fs::path(c).stem().string();
        } else {
          cfg.params = namedParams(c);
          cfg.label = c;
        }
      } catch (const std::exception& e) {
        throw cli::UsageError("--configs: " + std::string(e.what()));
      }
      if (std::string e = validate(cfg.params); !e.empty()) throw cli::UsageError("--configs: '" + c + "': " + e);
      for (const auto& o : configs)
        if (o.label == cfg.label) cfg.label += "#" + std::to_string(configs.size() + 1);
      configs.push_back(cfg);
    }
    if (configs.empty()) throw cli::UsageError("--configs: expected at least one parameter set");

    std::vector<std::string> peers;
    for (const auto& p : split(args.get("peers", "rgbd,icp,rgbdicp"))) {
      if (p == "none") continue;
      if (p == "rgbd") peers.push_back("RgbdOdometry");
      else if (p == "icp") peers.push_back("ICPOdometry");
      else if (p == "rgbdicp") peers.push_back("RgbdICPOdometry");
      else throw cli::UsageError("--peers: unknown peer '" + p + "' (expected rgbd, icp, rgbdicp or none)");
    }
#ifndef RGBDVO_HAVE_CV_RGBD
    if (!peers.empty()) std::cout << "note: OpenCV contrib rgbd not built in (libopencv-contrib-dev missing): no peers\n";
    peers.clear();
#endif

    std::ofstream csv;
    if (args.has("csv")) {
      csv.open(args.get("csv"));
      if (!csv) throw std::runtime_error(args.get("csv") + ": cannot open for writing");
      csv << "sequence,frames,method,kind,seed,mode,ate_m,rpe1s_m,rpe1s_deg,rpe1f_m,failed,keyframes,ms_median,ms_p95,ms_p99\n";
    }
    const std::string dump = args.get("dump-traj");
    if (!dump.empty()) fs::create_directories(dump);

    std::printf("# bench_vo\n\nconfigs: ");
    for (const auto& c : configs) std::printf("%s ", c.label.c_str());
    std::printf("| seeds 1-%d | %s | OpenCV threads %d | load %s\n", seeds,
                full ? "every seed through process()" : "seeds 2+ reuse seed 1's features after a self-check", cv::getNumThreads(),
                loadAvg().c_str());

    // summary[method][sequence] = ATE text
    std::map<std::string, std::map<std::string, std::string>> summary;
    std::vector<std::string> method_order, done_seqs;

    for (const auto& name : seq_names) {
      Sequence s;
      s.name = name;
      if (name.rfind("synth:", 0) == 0) {
        s.dir = synthFolder(name.substr(6), synth_frames, static_cast<uint64_t>(synth_seed), synth_cache);
      } else {
        s.dir = fs::path(data) / name;
        if (!fs::exists(s.dir)) {
          std::printf("\n%s: skipped (%s not found)\n", name.c_str(), s.dir.string().c_str());
          std::cerr << "[bench_vo] " << name << ": skipped (" << s.dir << " not found)\n";
          continue;
        }
      }
      {
        auto src = openSource("tum:" + s.dir.string());
        s.cam = src->camera();
        s.camera_how = src->describe();
      }
      s.gt = readTumTrajectory((s.dir / "groundtruth.txt").string());
      const auto t_seq = Clock::now();

      // Pass over the frames: every timed run, interleaved per frame.
      auto pass = [&](std::vector<Runner*>& rs, const std::string& what) {
        auto src = openSource("tum:" + s.dir.string());
        int k = 0, bad = 0;
        const auto t0 = Clock::now();
        for (;;) {
          SourceItem it = src->next();
          if (it.kind == SourceItem::Kind::kBadFrame) {
            if (bad++ == 0) std::cerr << "[bench_vo] warning: " << it.error << "\n";
            continue;
          }
          if (it.kind != SourceItem::Kind::kFrame) {
            if (it.kind == SourceItem::Kind::kFailed) throw std::runtime_error(it.error);
            break;
          }
          for (size_t j = 0; j < rs.size(); ++j) rs[(k + j) % rs.size()]->step(it.frame);
          ++k;
          if (k % 150 == 0) std::cerr << "[bench_vo] " << s.name << " " << what << ": frame " << k << " (" << static_cast<int>(msSince(t0) / 1000) << " s)\n";
        }
        if (bad) std::cerr << "[bench_vo] " << s.name << ": " << bad << " unreadable frames skipped\n";
        s.frames = k;
        std::cerr << "[bench_vo] " << s.name << " " << what << ": " << k << " frames, " << rs.size() << " runs in "
                  << static_cast<int>(msSince(t0) / 1000) << " s\n";
      };

      // Pass 1: seed 1 of every config (timed, caching features), the self-check runs (seed 2
      // through process()), all seeds with --full, and the peers.
      std::vector<std::unique_ptr<Runner>> owned;
      std::vector<Runner*> timed;
      std::vector<std::vector<FrameFeatures>> caches(configs.size());
      std::vector<VoRunner*> first(configs.size(), nullptr), check(configs.size(), nullptr);
      std::vector<std::vector<VoRunner*>> full_runs(configs.size());
      for (size_t c = 0; c < configs.size(); ++c) {
        const int n_full = full ? seeds : 1;
        for (int sd = 1; sd <= n_full; ++sd) {
          VoParams p = configs[c].params;
          p.seed = static_cast<uint64_t>(sd);
          auto r = std::make_unique<VoRunner>(s.cam, p, (!full && sd == 1 && seeds > 1) ? &caches[c] : nullptr, -1);
          r->res.method = configs[c].label;
          r->res.seed = static_cast<uint64_t>(sd);
          r->res.mode = "full";
          if (sd == 1) first[c] = r.get();
          full_runs[c].push_back(r.get());
          timed.push_back(r.get());
          owned.push_back(std::move(r));
        }
        if (!full && seeds > 1) {
          VoParams p = configs[c].params;
          p.seed = 2;
          auto r = std::make_unique<VoRunner>(s.cam, p, nullptr, check_frames);
          r->res.method = configs[c].label;
          r->res.seed = 2;
          r->res.mode = "check";
          check[c] = r.get();
          owned.push_back(std::move(r));
        }
      }
      std::vector<Runner*> pass1 = timed;
      for (auto* c : check)
        if (c) pass1.push_back(c);
      std::vector<Runner*> peer_runs;
#ifdef RGBDVO_HAVE_CV_RGBD
      for (const auto& pn : peers) {
        owned.push_back(makePeer(pn, s.cam));
        peer_runs.push_back(owned.back().get());
        pass1.push_back(owned.back().get());
      }
#endif
      pass(pass1, "pass 1 (" + std::to_string(timed.size()) + " timed rgbdvo runs, " + std::to_string(check.size() * (!full && seeds > 1)) +
                      " self-check runs, " + std::to_string(peer_runs.size()) + " peers)");

      // Seeds 2..N: from the cached features when the self-check passes, else a second pass.
      std::vector<MethodRows> rows;
      std::vector<std::string> check_lines;
      std::vector<Runner*> pass2;
      for (size_t c = 0; c < configs.size(); ++c) {
        MethodRows m;
        m.method = configs[c].label;
        for (auto* r : full_runs[c]) {
          m.runs.push_back(r->res);
          m.timed_ms.insert(m.timed_ms.end(), r->res.ms.begin(), r->res.ms.end());
        }
        if (!full && seeds > 1) {
          bool use_cache = first[c]->cache_ok;
          std::string verdict = use_cache ? "" : first[c]->cache_why;
          std::vector<RunResult> cached;
          if (use_cache) {
            for (int sd = 2; sd <= seeds; ++sd) {
              VoParams p = configs[c].params;
              p.seed = static_cast<uint64_t>(sd);
              Odometry odo(s.cam, p);
              RunResult rr;
              rr.method = configs[c].label;
              rr.seed = static_cast<uint64_t>(sd);
              rr.mode = "cached";
              for (const auto& fe : caches[c]) rr.record(odo.processFeatures(fe));
              cached.push_back(std::move(rr));
            }
            // Bit-equality against seed 2 through process() over the frames it ran.
            const RunResult& ref = check[c]->res;
            const RunResult& got = cached[0];
            const size_t n = ref.est.size();
            for (size_t i = 0; i < n && use_cache; ++i) {
              const bool same = i < got.est.size() && ref.status[i] == got.status[i] && ref.keyframe[i] == got.keyframe[i] &&
                                std::memcmp(ref.est[i].T_world_cam.matrix().data(), got.est[i].T_world_cam.matrix().data(), 16 * sizeof(double)) == 0;
              if (!same) {
                use_cache = false;
                verdict = "seed 2 differs from process() at frame " + std::to_string(i);
              }
            }
            if (use_cache)
              check_lines.push_back(m.method + ": seed 2 from reused features identical to process() (poses bit for bit, statuses, keyframes) over " +
                                    std::to_string(n) + " of " + std::to_string(s.frames) + " frames -> seeds 2-" + std::to_string(seeds) +
                                    " reuse seed 1's features");
          }
          if (use_cache) {
            for (auto& rr : cached) m.runs.push_back(std::move(rr));
          } else {
            check_lines.push_back(m.method + ": feature reuse NOT used (" + verdict + ") -> seeds 2-" + std::to_string(seeds) + " through process()");
            for (int sd = 2; sd <= seeds; ++sd) {
              VoParams p = configs[c].params;
              p.seed = static_cast<uint64_t>(sd);
              auto r = std::make_unique<VoRunner>(s.cam, p, nullptr, -1);
              r->res.method = configs[c].label;
              r->res.seed = static_cast<uint64_t>(sd);
              r->res.mode = "full-untimed";
              pass2.push_back(r.get());
              full_runs[c].push_back(r.get());
              owned.push_back(std::move(r));
            }
          }
          caches[c].clear();
          caches[c].shrink_to_fit();
        }
        rows.push_back(std::move(m));
      }
      if (!pass2.empty()) {
        pass(pass2, "pass 2 (" + std::to_string(pass2.size()) + " runs through process())");
        for (size_t c = 0; c < configs.size(); ++c)
          for (auto* r : full_runs[c])
            if (r->res.mode == "full-untimed") rows[c].runs.push_back(r->res);
      }
      for (auto* r : peer_runs) {
        MethodRows m;
        m.method = r->res.method;
        m.peer = true;
        m.runs.push_back(r->res);
        m.timed_ms = r->res.ms;
        rows.push_back(std::move(m));
      }

      // Metrics, CSV rows, trajectories.
      double rgbd_ms = kNaN;
      for (auto& m : rows) {
        for (auto& r : m.runs) evaluate(s.gt, r);
        if (m.method == "RgbdOdometry") rgbd_ms = median(m.timed_ms);
      }
      for (auto& m : rows)
        for (const auto& r : m.runs) {
          if (csv)
            csv << s.name << "," << s.frames << "," << r.method << "," << (r.peer ? "peer" : "rgbdvo") << "," << r.seed << "," << r.mode << ","
                << fmt(r.ate, 6) << "," << fmt(r.rpe_t, 6) << "," << fmt(r.rpe_r, 4) << "," << fmt(r.rpe1_t, 6) << "," << r.failed << ","
                << r.keyframes << "," << fmt(median(r.ms), 3) << "," << fmt(percentile(r.ms, 0.95), 3) << "," << fmt(percentile(r.ms, 0.99), 3)
                << "\n";
          if (!dump.empty()) {
            const std::string f = fileSafe(s.name) + "__" + fileSafe(r.method) + (r.peer ? "" : "__s" + std::to_string(r.seed)) + ".txt";
            writeTumTrajectory((fs::path(dump) / f).string(), r.est);
          }
        }
      if (csv) csv.flush();

      std::printf("\n## %s\n\n%d frames; %s; gt %zu poses; %s\n", s.name.c_str(), s.frames, s.camera_how.c_str(), s.gt.size(),
                  full ? "ms: all seeds pooled" : "ms: seed 1 (interleaved per frame with the peers)");
      for (const auto& l : check_lines) std::printf("- check: %s\n", l.c_str());
      std::printf("\n| method | ATE m median [min-max] | spread | RPE 1 s m | RPE 1 s deg | RPE 1 f m | failed | keyframes | ms med | ms p95 | ms p99 | x RgbdOdometry |\n");
      std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
      for (const auto& m : rows) {
        const auto ate = collect(m.runs, [](const RunResult& r) { return r.ate; });
        const auto [lo, hi] = std::minmax_element(ate.begin(), ate.end());
        const double med = median(ate);
        const double ms_med = median(m.timed_ms);
        std::printf("| %s%s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", m.peer ? "cv::" : "rgbdvo ", m.method.c_str(),
                    m.peer ? fmt(med).c_str() : rangeText(ate, 4).c_str(),
                    m.peer ? "-" : (fmt(100 * (*hi - *lo) / med, 1) + " %").c_str(),
                    fmt(median(collect(m.runs, [](const RunResult& r) { return r.rpe_t; }))).c_str(),
                    fmt(median(collect(m.runs, [](const RunResult& r) { return r.rpe_r; })), 3).c_str(),
                    fmt(median(collect(m.runs, [](const RunResult& r) { return r.rpe1_t; }))).c_str(),
                    rangeText(collect(m.runs, [](const RunResult& r) { return double(r.failed); }), 0).c_str(),
                    m.peer ? "-" : rangeText(collect(m.runs, [](const RunResult& r) { return double(r.keyframes); }), 0).c_str(),
                    fmt(ms_med, 1).c_str(), fmt(percentile(m.timed_ms, 0.95), 1).c_str(), fmt(percentile(m.timed_ms, 0.99), 1).c_str(),
                    fmt(ms_med / rgbd_ms, 2).c_str());
        const std::string key = (m.peer ? "cv::" : "rgbdvo ") + m.method;
        if (std::find(method_order.begin(), method_order.end(), key) == method_order.end()) method_order.push_back(key);
        summary[key][s.name] = m.peer ? fmt(med) : rangeText(ate, 4);
      }
      done_seqs.push_back(s.name);
      std::printf("\n(%s: %.0f s wall, load %s)\n", s.name.c_str(), msSince(t_seq) / 1000, loadAvg().c_str());
      std::fflush(stdout);
    }

    if (!done_seqs.empty()) {
      std::printf("\n## Summary: ATE RMSE m, SE(3)-aligned (rgbdvo: median [min-max] over seeds 1-%d)\n\n| method |", seeds);
      for (const auto& s : done_seqs) std::printf(" %s |", s.c_str());
      std::printf("\n|---|");
      for (size_t i = 0; i < done_seqs.size(); ++i) std::printf("---|");
      std::printf("\n");
      for (const auto& m : method_order) {
        std::printf("| %s |", m.c_str());
        for (const auto& s : done_seqs) {
          auto it = summary[m].find(s);
          std::printf(" %s |", it == summary[m].end() ? "-" : it->second.c_str());
        }
        std::printf("\n");
      }
    }
    std::printf("\n(bench_vo: %.0f s wall in all, load %s)\n", msSince(t_start) / 1000, loadAvg().c_str());
    return 0;
  } catch (const cli::UsageError& e) {
    std::cerr << "bench_vo: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_vo: error: " << e.what() << "\n";
    return 1;
  }
}
