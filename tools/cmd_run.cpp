// rgbdvo run: replay a source (or run a live one) through the odometry and the sinks.
#include "config/config.hpp"
#include "core/text.hpp"
#include "drivers/frame_source.hpp"
#include "rgbdvo/version.hpp"
#include "tools/app/cli.hpp"
#include "tools/app/log.hpp"
#include "tools/app/online_hook.hpp"
#include "tools/app/outputs.hpp"
#include "tools/app/report.hpp"
#include "tools/app/run_eval.hpp"
#include "tools/app/runtime.hpp"
#include "tools/app/sinks.hpp"
#ifdef RGBDVO_HAVE_LCM
#include "lcm/bus.hpp"
#endif

#include <opencv2/core.hpp>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <limits>
#include <mutex>
#include <sstream>

using namespace rgbdvo;

namespace {

const char* kHelp = R"(usage: rgbdvo run --source SPEC --trajectory OUT.txt [options]

Runs the odometry on a frame source and writes the camera trajectory (TUM format: timestamp
tx ty tz qx qy qz qw, camera to world), per-frame stats, and optionally publishes over LCM.
At the end it prints frames, failures by status, dropped/skipped counts, median ms per stage,
and ATE/RPE when ground truth is known (--gt, or the source's own).

  --source SPEC        tum:DIR | synth:NAME | openni2: | openni2:URI | openni2:FILE.oni
  --config FILE        run configuration (see config/rgbdvo.yaml); options below override it
  --params P           keyframe | manual | op1 | op2 | FILE (YAML parameter file)
                       (default: %DEFAULT_PARAMS%); the paper's sets select method paper
  --method M           keyframe (frame-to-keyframe MSAC + motion prior + noise-weighted
                       refinement) | paper (the paper's frame-to-frame two-loop RANSAC)
  --trajectory OUT     TUM trajectory, written and flushed line by line (required)
  --stats OUT.csv      one row per frame: every result field, stage times, counters
  --lcm URL            publish rgbdvo.pose_t / odometry_t / tuning_event_t: memq://,
                       udpm://239.255.76.67:7667?ttl=0 (needs a multicast route),
                       file://LOG?mode=w (record a log); poses in the body frame of the
                       config's T_body_camera (lcm/README.md); an empty URL is refused
  --realtime           pace replay at the recorded rate (frames are then dropped, oldest
                       first, when the VO falls behind; without it replay processes every frame,
                       .oni recordings too: openni2:FILE.oni plays at ?speed=0 unless given)
  --queue N            frames buffered between capture and VO (default 4)
  --camera P|FILE      camera preset (ros_default, tum_fr1, tum_fr2, tum_fr3, kinect_v1,
                       xtion, astra, d435, d455, azure_kinect) or YAML file
  --seed S             RANSAC seed (and synthetic sources' seed)
  --frames N           stop after N frames
  --gt GT.txt          ground truth (TUM format) for ATE/RPE
  --online             on-line tuning (tuner/README_online.md): when fewer than
                       online_tuner.trigger_survivors keypoints survive RANSAC, tune tau_A on
                       the last frames within online_tuner.budget_ms and swap the result in
                       between frames; with --stats OUT.csv, OUT.params.csv maps every
                       params_version to its parameters
  --online-fitness F   self (default: no ground truth needed) | rpe (window RPE vs --gt)
  --quiet              no progress line
  --progress           progress (frames done of total, ETA) also when stderr is not a
                       terminal: a plain line every 2 s
  --log-level L, --log-file F   see `rgbdvo --help`
Outputs: one equal to an input or to another output is refused (exit 2, naming both); each is
written as NAME.partial and renamed into place at the end, so a run that fails before its
first frame leaves the previous files. Signals: SIGINT/SIGTERM/SIGHUP at any moment finish the
frame in hand and put whole outputs in place (a second one: exit 130 at once, written lines
kept); SIGPIPE is ignored, a closed stdout/stderr only drops console lines (counted in the log).
Exit codes: 0 done (also after a stop signal), 2 usage or config error (every setting and
output path is checked before the source is opened), 1 runtime error (unreadable input, source
failure, LCM unreachable or publishing failed, a failed write: disk full, log file, ...; no frame
produced a pose; more than one frame and none tracked).
)";

// The log file of a file:// URL that writes (mode=w or mode=a), else "".
std::string lcmLogPath(const std::string& url) {
  if (url.rfind("file://", 0) != 0) return "";
  const std::string rest = url.substr(7);
  const std::string query = rest.find('?') == std::string::npos ? "" : rest.substr(rest.find('?'));
  if (query.find("mode=w") == std::string::npos && query.find("mode=a") == std::string::npos) return "";
  return rest.substr(0, rest.find('?'));
}
bool lcmLogAppends(const std::string& url) { return url.find("mode=a") != std::string::npos && url.find("mode=w") == std::string::npos; }
// The same URL writing to `path` instead.
std::string withLogPath(const std::string& url, const std::string& path) {
  const size_t q = url.find('?');
  return "file://" + path + (q == std::string::npos ? "" : url.substr(q));
}

// Everything `rgbdvo run` reads, for OutputFiles::check: the settings files, the ground truth
// and the source's files (a TUM folder's lists, ground truth, camera file and image folders, a
// recording).
void addRunInputs(OutputFiles& o, const std::string& spec, const std::string& config, const std::string& params,
                  const std::string& gt, const std::string& camera_file) {
  o.addInput("--config", config);
  o.addInput("--params", params);
  o.addInput("--gt", gt);
  o.addInput("--camera", camera_file);
  namespace fs = std::filesystem;
  std::error_code ec;
  if (spec.rfind("tum:", 0) == 0 && spec.size() > 4) {
    const fs::path arg(spec.substr(4));
    fs::path root = arg;
    if (fs::is_regular_file(arg, ec)) {
      o.addInput("the source's association list", arg.string());
      root = arg.has_parent_path() ? arg.parent_path() : fs::path(".");
    }
    for (const char* f : {"rgb.txt", "depth.txt", "associations.txt", "associate.txt", "groundtruth.txt", "camera.yaml"})
      o.addInput(std::string("the source's ") + f, (root / f).string());
    o.addInput("the source's image folder", (root / "rgb").string(), true);
    o.addInput("the source's image folder", (root / "depth").string(), true);
    o.addInput("the source folder", root.string());
  } else if (spec.rfind("openni2:", 0) == 0 && spec.size() > 8) {
    const std::string f = spec.substr(8, spec.find('?') == std::string::npos ? std::string::npos : spec.find('?') - 8);
    o.addInput("the source recording", f);
  } else if (spec.rfind("synth:", 0) == 0 && spec.size() > 6) {
    if (fs::is_directory(spec.substr(6), ec)) o.addInput("the source folder", spec.substr(6), true);
  }
}

std::string sigName(int s) {
  return s == SIGINT ? "SIGINT" : s == SIGTERM ? "SIGTERM" : s == SIGHUP ? "SIGHUP" : std::to_string(s);
}

// Every setting of a run, checked before any source, bus or output is opened.
struct RunSetup {
  RunConfig cfg;
  std::string spec, traj_path, stats_path, params_log, lcm_url_in, lcm_log, cfg_name;
  VoParams params;
  SourceOptions so;
  RuntimeOptions ro;
  long long frames = 0;
  bool has_stats = false, camera_from_cli = false, online = false, quiet = false, progress = false;
};

// The on-line tuner's options from the configuration, a usage error when invalid.
OnlineTunerOptions checkedOnlineOptions(const RunSetup& r, const Trajectory& gt_traj) {
  OnlineTunerOptions o;
  try {
    o = onlineOptions(r.cfg, gt_traj);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(r.cfg_name + "online_tuner: " + e.what());
  }
  if (std::string e = o.validate(); !e.empty()) throw cli::UsageError(r.cfg_name + "online_tuner: " + e);
  return o;
}

// --camera: a YAML file (loaded now: a ConfigError, exit 2, rather than from inside the source)
// or a preset.
void parseCamera(const cli::Args& a, RunSetup& r) {
  if (!a.has("camera")) return;
  const std::string c = a.get("camera");
  r.camera_from_cli = true;
  if (std::filesystem::exists(c) || c.find(".yaml") != std::string::npos || c.find(".yml") != std::string::npos) {
    r.so.camera_file = c;
    loadCameraFile(c);
  } else {
    try {
      CameraIntrinsics::preset(c);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(std::string("--camera: ") + e.what());
    }
    r.so.camera_preset = c;
  }
}

// Every setting is checked before any source, bus or output is opened: a usage or config
// error exits 2 at once, whatever section it is in.
RunSetup parseRunOptions(const cli::Args& a) {
  RunSetup r;
  RunConfig& cfg = r.cfg;
  if (a.has("config")) cfg = loadRunConfig(a.get("config"));
  r.spec = a.get("source", cfg.source);
  if (r.spec.empty()) throw cli::UsageError("missing --source (or `source:` in --config)");
  r.traj_path = a.require("trajectory");

  r.params = cfg.params;
  if (a.has("params")) r.params = resolveParams(a.get("params"), r.params);
  if (a.has("method")) {
    VoMethod m;
    if (!parseMethod(a.get("method"), &m)) throw cli::UsageError("--method = '" + a.get("method") + "': expected keyframe or paper");
    selectMethod(&r.params, m);
  }
  if (a.has("seed")) {
    const uint64_t seed = a.getUnsigned64("seed", 0);
    r.params.seed = seed;
    r.so.seed = seed;
  }
  if (const std::string e = validate(r.params); !e.empty()) throw cli::UsageError("parameters: " + e);
  r.frames = a.getInt("frames", 0, 0, std::numeric_limits<int>::max());
  r.so.frames = static_cast<int>(r.frames);
  parseCamera(a, r);
  r.ro.queue_capacity = static_cast<size_t>(a.getInt("queue", cfg.queue_capacity, 1, 1000));
  r.ro.realtime = a.flag("realtime") || cfg.realtime;
  // A recording (.oni) follows the replay rule of every other source: every frame as fast as the
  // VO goes, at the recorded rate only with --realtime (an explicit ?speed= in SPEC still wins).
  r.so.playback_speed = r.ro.realtime ? 1.0 : 0.0;
  r.ro.max_frames = static_cast<uint64_t>(r.frames);

  r.online = a.flag("online") || cfg.online_enabled;
  if (a.has("online-fitness")) cfg.online_fitness = a.get("online-fitness");
  r.cfg_name = a.has("config") ? a.get("config") + ": " : "";
  if (r.online) checkedOnlineOptions(r, {});

  r.lcm_url_in = a.has("lcm") ? a.get("lcm") : cfg.lcm_url;
  r.has_stats = a.has("stats");
  if (r.has_stats) r.stats_path = a.get("stats");
  if (r.online && a.has("stats")) {
    r.params_log = a.get("stats");
    if (r.params_log.size() > 4 && r.params_log.compare(r.params_log.size() - 4, 4, ".csv") == 0) r.params_log.resize(r.params_log.size() - 4);
    r.params_log += ".params.csv";
  }
  r.lcm_log = lcmLogPath(r.lcm_url_in);
  r.quiet = a.flag("quiet");
  r.progress = a.flag("progress");
  return r;
}

// What a run writes, and the LCM publisher: opened before the source, finished at the end.
struct RunOutputs {
  explicit RunOutputs(OutputFiles& f) : files(f) {}
  OutputFiles& files;
  std::shared_ptr<TrajectorySink> traj;
  std::shared_ptr<StatsCsvSink> stats;
  std::shared_ptr<OnlineTuner*> tuner_slot = std::make_shared<OnlineTuner*>(nullptr);
  std::shared_ptr<ParamsVersionSink> params;
  std::shared_ptr<TrajectoryCollector> collector = std::make_shared<TrajectoryCollector>();
#ifdef RGBDVO_HAVE_LCM
  std::shared_ptr<LcmPublisher> publisher;
#endif
};

// Outputs against inputs and each other: resolved paths, refused (exit 2) when two coincide.
void checkOutputPaths(const cli::Args& a, const RunSetup& r, OutputFiles& outputs) {
  addRunInputs(outputs, r.spec, a.has("config") ? a.get("config") : "", a.has("params") ? a.get("params") : "",
               a.has("gt") ? a.get("gt") : "", r.so.camera_file);
  outputs.addOutput("--trajectory", r.traj_path);
  if (a.has("stats")) outputs.addOutput("--stats", a.get("stats"));
  if (!r.params_log.empty()) outputs.addOutput("the parameter log", r.params_log);
  if (!r.lcm_log.empty()) outputs.addOutput("the LCM log", r.lcm_log, lcmLogAppends(r.lcm_url_in));
  if (const std::string lf = log::filePath(); !lf.empty()) outputs.addOutput("--log-file", lf, true);
  outputs.check();
}

// Ground truth given by the user: a regular file, read now (a FIFO or /dev/zero never ends).
GroundTruth userGroundTruth(const cli::Args& a) {
  GroundTruth gt;
  if (a.has("gt")) {
    const std::string g = a.get("gt");
    if (const std::string why = regularFileProblem(g); !why.empty()) throw cli::UsageError("--gt " + g + ": " + why);
    gt = GroundTruth{readTumTrajectory(g), g};
    if (gt.traj.empty()) throw std::runtime_error("--gt " + g + ": no poses in the file");
  }
  return gt;
}

// LCM before the outputs and the source: an unreachable URL should fail before any frame is read.
void openPublisher(const cli::Args& a, const RunSetup& r, RunOutputs& o) {
  if (a.has("lcm") && a.get("lcm").empty())
    throw cli::UsageError("--lcm '': expected a URL (memq://, udpm://ADDR:PORT?ttl=N, file://LOG?mode=w); "
                          "leave --lcm out to publish nothing");
  const std::string lcm_url = r.lcm_log.empty() ? r.lcm_url_in : withLogPath(r.lcm_url_in, o.files.writePath(r.lcm_log));
#ifdef RGBDVO_HAVE_LCM
  if (!lcm_url.empty()) {
    const RunConfig& cfg = r.cfg;
    LcmChannels ch{cfg.pose_channel, cfg.odometry_channel, cfg.tuning_channel, cfg.info_channel};
    o.publisher = std::make_shared<LcmPublisher>(LcmBus::open(lcm_url), ch);
    o.publisher->setBodyFrame(cfg.T_body_camera);
    // Losing the network is loud: the first failure and each recovery are logged at once.
    o.publisher->onStateChange([](const std::string& m) { log::warning(m); });
    o.publisher->setHostUtime(cfg.lcm_host_utime);
  }
#else
  if (!lcm_url.empty()) throw std::runtime_error("--lcm " + lcm_url + ": this build has no LCM (configure with -DRGBDVO_WITH_LCM=ON)");
#endif
}

// Outputs before the source: an unwritable path is a usage error found at once. Each is
// written under a temporary name (OutputFiles) and renamed into place when the run ends, so a
// run that fails before its first frame leaves every file that was there as it was.
void openOutputs(const RunSetup& r, RunOutputs& o) {
  auto openOutput = [&](auto make) {
    try {
      return make();
    } catch (const OpenForWritingError& e) {
      throw cli::UsageError(e.what());
    }
  };
  o.traj = openOutput([&] { return std::make_shared<TrajectorySink>(r.traj_path, o.files.writePath(r.traj_path)); });
  if (r.has_stats)
    o.stats = openOutput([&] { return std::make_shared<StatsCsvSink>(r.stats_path, o.files.writePath(r.stats_path)); });
  if (!r.params_log.empty()) {
    o.params = openOutput([&] {
      return std::make_shared<ParamsVersionSink>(
          r.params_log, [slot = o.tuner_slot](int v) { return *slot ? (*slot)->paramsForVersion(v) : std::nullopt; },
          o.files.writePath(r.params_log));
    });
  }
}

// The sinks of a run, in order: trajectory, stats, parameter log, LCM, collector, log, progress.
void attachSinks(Runtime& rt, const RunSetup& r, RunOutputs& o) {
  rt.addSink(o.traj);
  if (o.stats) rt.addSink(o.stats);
  if (o.params) rt.addSink(o.params);
#ifdef RGBDVO_HAVE_LCM
  if (o.publisher) {
    // Every knob that runs: the paper's theta first (what older readers take), then the method by
    // name and the rest of the table in its order.
    std::string knobs;
    for (const ParamSpec& s : paramTable()) {
      std::ostringstream v;
      if (std::string(s.name) == "method") v << (r.params.vo_method() == VoMethod::kKeyframe ? "keyframe" : "paper");
      else v << std::setprecision(10) << getParam(r.params, s);
      knobs += (knobs.empty() ? "" : " ") + std::string(s.name) + "=" + v.str();
    }
    o.publisher->publishInfo(rt.source().describe(), knobs);
    rt.addSink(std::make_shared<LcmSink>(o.publisher));
  }
#endif
  rt.addSink(o.collector);
  rt.addSink(std::make_shared<LogSink>(std::cerr));
  if (!r.quiet && (r.progress || cli::stderrIsTty())) {
    // Live sources have no total; a --frames limit caps a replay's.
    int64_t total = rt.source().isLive() ? -1 : rt.source().frameCount();
    if (total >= 0 && r.frames > 0) total = std::min<int64_t>(total, r.frames);
    rt.addSink(std::make_shared<ProgressSink>(std::cerr, total, cli::stderrIsTty()));
  }
}

// Stop signals: the first one requests a clean stop of the runtime (once it runs), a second one
// exits at once.
class RunStopper {
 public:
  explicit RunStopper(OutputFiles& outputs)
      : stopper_([this, &outputs](int) {
          // A second signal means the user does not want to wait for the frame in hand: every
          // output is already flushed line by line, so leaving at once loses nothing written.
          if (n_signals_.fetch_add(1) > 0) {
            std::fputs("rgbdvo run: second signal: exiting now\n", stderr);
            try {
              outputs.commit();  // every line is flushed: what was written is put in place
            } catch (...) {
            }
            std::_Exit(130);
          }
          stop_flag_.store(true);
          std::lock_guard<std::mutex> lk(rt_mu_);
          if (rt_ptr_) rt_ptr_->requestStop();
        }) {}

  // The run loop: the runtime is stoppable by a signal while it runs.
  RunSummary run(Runtime& rt) {
    {
      std::lock_guard<std::mutex> lk(rt_mu_);
      rt_ptr_ = &rt;
    }
    if (stop_flag_.load()) rt.requestStop();
    RunSummary s = rt.run();
    {
      std::lock_guard<std::mutex> lk(rt_mu_);
      rt_ptr_ = nullptr;
    }
    return s;
  }
  int signalReceived() const { return stopper_.signalReceived(); }

 private:
  std::atomic<bool> stop_flag_{false};
  // The runtime the watcher thread may stop; the mutex keeps it alive while the watcher uses it
  // (an atomic pointer alone let the watcher call requestStop on a runtime being destroyed).
  std::mutex rt_mu_;
  Runtime* rt_ptr_ = nullptr;
  std::atomic<int> n_signals_{0};
  SignalStopper stopper_;  // last: its watcher thread uses the members above
};

// The exit rule: why a run that did not fail outright still failed ("" when it did not): no
// frame produced a pose, or more than one frame and none tracked. A stopped run is never one.
std::string runFailure(const RunSummary& s, uint64_t poses_written) {
  if (s.failed) return s.failure;
  if (s.stopped) return "";
  const auto ok = s.by_status.find(VoStatus::kSuccess);
  if (poses_written == 0)
    return "no frame produced a pose (" + std::to_string(s.counters.captured) + " captured, " +
           std::to_string(s.counters.skipped) + " skipped as bad input, " + std::to_string(s.counters.processed) +
           " processed)";
  if (s.counters.processed > 1 && (ok == s.by_status.end() || ok->second == 0))
    return "no frame was tracked: " + std::to_string(s.counters.processed) + " processed, none SUCCESS (" +
           statusCounts(s) + ")";
  return "";
}

// Closes the files (a failing close is reported too) and decides what happens to them: a run
// that produced frames (or ended cleanly) puts its files in place; one that fails before any
// frame keeps the previous files. Returns the run's fatal error, "" when none.
std::string finishOutputs(RunSummary& s, RunOutputs& o) {
  try {
    o.traj->close();
  } catch (const std::exception& e) {
    if (!s.failed) s.failed = true, s.failure = e.what();
  }
#ifdef RGBDVO_HAVE_LCM
  if (o.publisher && !s.failed)
    if (const std::string e = o.publisher->writeError(); !e.empty()) s.failed = true, s.failure = e;
#endif
  std::string fatal = runFailure(s, o.traj->posesWritten());
  if (fatal.empty() || s.counters.processed > 0) {
    try {
      o.files.commit();
    } catch (const std::exception& e) {
      if (fatal.empty()) fatal = e.what();
    }
  } else {
    o.files.discard();
  }
  return fatal;
}

// The summary, in one console write (a closed stdout drops it, counted, see log::console).
// Messages that never reached LCM are the "LCM unreachable" of the exit codes: `fatal` when no
// other error was.
void printSummary(const Runtime& rt, const RunSummary& s, const RunSetup& r, RunOutputs& o, OnlineTuner* tuner,
                  const GroundTruth& gt, std::string& fatal) {
  std::ostringstream out;
  out << "source:     " << rt.source().describe() << "\n";
  printRunSummary(out, s);
#ifdef RGBDVO_HAVE_LCM
  if (o.publisher) {
    const PublisherStats ps = o.publisher->stats();
    out << "lcm:        " << ps.published << " messages published to " << r.lcm_url_in << " (" << ps.dropped_full
              << " dropped: queue full, " << ps.publish_errors << " publish errors)\n";
    if (ps.publish_errors > 0 && fatal.empty())
      fatal = "LCM " + r.lcm_url_in + ": " + std::to_string(ps.publish_errors) + " of " +
              std::to_string(ps.published + ps.publish_errors) + " messages could not be published";
  }
#endif
  if (tuner) {
    tuner->shutdown();
    printOnlineSummary(out, *tuner);
    if (!r.params_log.empty()) out << "params log: " << r.params_log << "\n";
  }
  // What is on disk, never more: the count of whole lines that reached the file.
  out << "trajectory: " << r.traj_path << " (" << o.traj->posesWritten() << " poses)\n";
  printAccuracy(out, o.collector->trajectory(), gt);
  log::console(std::cout, out.str());
  if (const unsigned long long d = log::consoleDrops(); d > 0)
    log::fileOnly(log::Level::kWarning, "rgbdvo run: " + std::to_string(d) + " console writes dropped (closed stdout/stderr)");
}

}  // namespace

static int runCommand(const std::vector<std::string>& argv) {
  if (cli::wantsHelp(argv)) {
    std::string help = kHelp;
    help.replace(help.find("%DEFAULT_PARAMS%"), 16, kDefaultParams);
    std::cout << help;
    return 0;
  }
  cli::Args a(argv, {"realtime", "quiet", "online", "progress"},
              {"source", "config", "params", "method", "trajectory", "stats", "lcm", "camera", "seed", "frames", "gt", "queue",
               "online-fitness"});
  if (!a.positional().empty()) throw cli::UsageError("unexpected argument '" + a.positional()[0] + "'");
  const RunSetup r = parseRunOptions(a);
  OutputFiles files;
  checkOutputPaths(a, r, files);
  GroundTruth gt = userGroundTruth(a);
  // Signals first: from here on SIGINT/SIGTERM/SIGHUP request a clean stop instead of killing us.
  RunStopper stopper(files);
  RunOutputs o(files);
  openPublisher(a, r, o);
  openOutputs(r, o);

  std::unique_ptr<FrameSource> source = openSource(r.spec, r.so);
  const CameraIntrinsics camera = (!r.camera_from_cli && r.cfg.has_camera) ? r.cfg.camera : source->camera();
  if (const std::string e = camera.validate(); !e.empty()) throw std::runtime_error("camera: " + e);
  // Ground truth: --gt, else the source's own (a TUM folder's groundtruth.txt, a scenario's).
  if (!a.has("gt")) gt = sourceGroundTruth(r.spec, *source, r.so.frames, r.so.seed);

  OnlineTunerOptions online_opt;
  if (r.online) {
    online_opt = checkedOnlineOptions(r, gt.traj);
    // The VO keeps one core: its AKAZE runs single-threaded, the tuner's job thread takes the other.
    if (r.cfg.online_opencv_threads > 0) cv::setNumThreads(r.cfg.online_opencv_threads);
  }
  // With the tuner on, the live VO detects down to the bottom of its tau box (and selects by
  // response), so that a job never detects a window frame again.
  Runtime rt(std::move(source), camera, r.online ? withDetectionFloor(r.params, online_opt) : r.params, r.ro);
  std::shared_ptr<OnlineTuner> tuner;
  if (r.online) tuner = attachOnlineTuner(rt, r.params, online_opt);
  *o.tuner_slot = tuner.get();
  attachSinks(rt, r, o);
  log::info("rgbdvo " + std::string(kVersion) + " run: " + rt.source().describe() + ", trajectory " + r.traj_path +
            (r.lcm_url_in.empty() ? "" : ", LCM " + r.lcm_url_in));

  RunSummary s = stopper.run(rt);
  if (stopper.signalReceived())
    log::console(std::cerr, "rgbdvo run: " + sigName(stopper.signalReceived()) + ": stopped after " +
                                std::to_string(s.counters.processed) + " frames; outputs flushed\n");
  std::string fatal = finishOutputs(s, o);
  printSummary(rt, s, r, o, tuner.get(), gt, fatal);
  if (!fatal.empty()) throw std::runtime_error(fatal);
  return 0;
}

static const bool kReg = cli::registerCommand("run", "run the odometry on a source; trajectory, stats, LCM", runCommand);
