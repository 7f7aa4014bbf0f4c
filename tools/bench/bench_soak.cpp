// bench_soak: the whole real-time loop for a long time, to show that nothing leaks, nothing is
// lost and the VO's latency does not drift.
//
// Frames: a ring of rendered synth: frames (default low-texture 120..219, around the start of
// its hard segment, so the on-line tuner triggers now and then), played forward then backward
// without end, re-stamped at --fps and paced in real time (capture thread -> bounded queue ->
// VO thread, drop-oldest when the VO falls behind). The loop runs with the on-line tuner
// attached and these sinks: trajectory file, stats CSV, an LCM publisher on memq:// with a
// subscriber thread counting every message, and a second publisher writing a file:// log.
//
// Every --sample-s (default 60 s) it prints one row: frames processed and dropped in the
// interval, the VO's process time p50/p99/max (Odometry::process, ms), RSS (MiB), the malloc
// heap (glibc mallinfo2, all arenas: bytes in use by the program and bytes free but kept by the
// allocator), threads, messages the subscriber got, tuning jobs so far; the rows also go to
// OUT/soak/samples.csv (tools/bench/plot_soak.py draws them). At the end: the RSS slope (least
// squares over the samples after the first, and over the last 20 minutes, MiB per hour), and
// the accounting: trajectory lines, stats rows, subscriber poses and log events against frames
// processed.
//
// Phases after the soak (each --phase-s, default 60 s), same loop:
//   slow-subscriber  the memq subscriber sleeps --slow-ms (default 200) per message, slower than
//                    the messages arrive: what it costs the VO, what the publisher drops, RSS.
//   stalled-source   the source delivers nothing for --stall-s (default 20) in the middle: the
//                    run must carry on afterwards with no frame lost and no drop.
//
// Usage: bench_soak [--minutes M] [--fps F] [--sample-s S] [--phase-s S] [--slow-ms MS]
//                   [--stall-s S] [--scenario NAME --first N --count N] [--out DIR] [--no-phases]
#ifdef RGBDVO_HAVE_LCM
#include "config/config.hpp"
#include "drivers/synth_source.hpp"
#include "lcm/bus.hpp"
#include "tools/app/cli.hpp"
#include "tools/app/online_hook.hpp"
#include "tools/app/report.hpp"
#include "tools/app/runtime.hpp"
#include "tools/app/sinks.hpp"

#include <lcm/lcm-cpp.hpp>

#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>
#include <unistd.h>

using namespace rgbdvo;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double rssMiB() {
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// Where the resident memory is: the malloc heap the program holds, what the allocator keeps free
// (in its arenas, not returned to the system), and the thread count (glibc gives each thread
// that allocates concurrently an arena of its own, up to 8 per core).
struct HeapSample {
  double used_mib = 0, free_mib = 0;
  int threads = 0;
};

HeapSample heapSample() {
  const struct mallinfo2 mi = ::mallinfo2();
  HeapSample h;
  h.used_mib = static_cast<double>(mi.uordblks + mi.hblkhd) / (1024.0 * 1024.0);
  h.free_mib = static_cast<double>(mi.fordblks) / (1024.0 * 1024.0);
  std::ifstream st("/proc/self/status");
  for (std::string line; std::getline(st, line);)
    if (line.rfind("Threads:", 0) == 0) h.threads = std::atoi(line.c_str() + 8);
  return h;
}

/// Frames [first, first + count) of a scenario, rendered once, then replayed forward and backward
/// forever with utimes at `fps`. A stall of `stall_s` seconds happens once when `stall_at` frames
/// have been delivered (0 = never).
class RingSource : public FrameSource {
 public:
  RingSource(std::vector<Frame> frames, CameraIntrinsics cam, double fps, uint64_t stall_at, double stall_s)
      : frames_(std::move(frames)), cam_(cam), period_us_(static_cast<int64_t>(1e6 / fps)), stall_at_(stall_at),
        stall_s_(stall_s) {}
  SourceItem next() override {
    if (stall_at_ > 0 && n_ == stall_at_) {
      std::this_thread::sleep_for(std::chrono::duration<double>(stall_s_));
      stalled_ = true;
    }
    const size_t m = frames_.size();
    const size_t k = n_ % (2 * m - 2);
    const Frame& src = frames_[k < m ? k : 2 * m - 2 - k];
    SourceItem it;
    it.kind = SourceItem::Kind::kFrame;
    // Fresh buffers per frame, as a camera driver hands out.
    it.frame.rgb = src.rgb.clone();
    it.frame.depth = src.depth.clone();
    it.frame.source_name = src.source_name;
    it.frame.seq = n_;
    // A stall is a gap in the source's own clock too (a camera that stopped delivering).
    it.frame.utime = static_cast<int64_t>(n_) * period_us_ + (stalled_ ? static_cast<int64_t>(stall_s_ * 1e6) : 0);
    ++n_;
    return it;
  }
  CameraIntrinsics camera() const override { return cam_; }
  std::string describe() const override { return "ring of " + std::to_string(frames_.size()) + " synth frames"; }

 private:
  std::vector<Frame> frames_;
  CameraIntrinsics cam_;
  int64_t period_us_;
  uint64_t stall_at_;
  double stall_s_;
  bool stalled_ = false;
  uint64_t n_ = 0;
};

/// Per-interval figures, filled on the VO thread, read by the sampler.
class SamplerSink : public Sink {
 public:
  void onFrame(const FrameResult& r, const RunCounters& c) override {
    std::lock_guard<std::mutex> lk(mu_);
    ms_.push_back(r.times.total);
    processed_ = c.processed;
    dropped_ = c.dropped;
  }
  struct Interval {
    std::vector<double> ms;
    uint64_t processed = 0, dropped = 0;
  };
  Interval take() {
    std::lock_guard<std::mutex> lk(mu_);
    Interval i{std::move(ms_), processed_, dropped_};
    ms_.clear();
    return i;
  }

 private:
  std::mutex mu_;
  std::vector<double> ms_;
  uint64_t processed_ = 0, dropped_ = 0;
};

/// Counts messages on a memq bus; sleeps `slow_ms` per message when asked to.
struct Subscriber {
  std::shared_ptr<LcmBus> bus;
  std::atomic<uint64_t> poses{0}, odometry{0}, tuning{0};
  std::atomic<int> slow_ms{0};
  std::atomic<bool> run{true};
  std::thread t;
  void on(const lcm::ReceiveBuffer*, const std::string& ch) {
    if (ch == "RGBDVO_POSE") ++poses;
    else if (ch == "RGBDVO_ODOMETRY") ++odometry;
    else ++tuning;
    if (const int s = slow_ms.load()) std::this_thread::sleep_for(std::chrono::milliseconds(s));
  }
  explicit Subscriber(std::shared_ptr<LcmBus> b) : bus(std::move(b)) {
    bus->lcm().subscribe("RGBDVO_.*", &Subscriber::on, this);
    t = std::thread([this] {
      while (run.load()) bus->lcm().handleTimeout(50);
    });
  }
  ~Subscriber() {
    run.store(false);
    t.join();
  }
};

struct Options {
  double minutes = 30, fps = 10, sample_s = 60, phase_s = 60, stall_s = 20;
  int slow_ms = 200;
  std::string scenario = "low-texture";
  int first = 120, count = 100;
  std::string out;
  bool phases = true;
};

double percentile(std::vector<double> v, double q) { return v.empty() ? 0 : quantile(std::move(v), q); }

struct PhaseResult {
  RunSummary summary;
  uint64_t traj_lines = 0, stats_rows = 0, sub_poses = 0, sub_odometry = 0, log_events = 0, log_odometry = 0;
  PublisherStats memq, file;
  std::vector<double> rss;
  uint64_t jobs = 0;
};

int64_t countLines(const fs::path& p) {
  std::ifstream in(p);
  int64_t n = 0;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') ++n;
  return n;
}

/// Runs the loop for `seconds`; prints a row every sample_s when `table`.
PhaseResult runPhase(const std::string& name, const std::vector<Frame>& ring, const CameraIntrinsics& cam, const Options& o,
                     double seconds, int slow_ms, uint64_t stall_at, bool table) {
  const fs::path dir = fs::path(o.out) / name;
  fs::create_directories(dir);
  RuntimeOptions ro;
  ro.realtime = true;
  ro.overflow = OverflowPolicy::kDropOldest;
  RunConfig cfg;
  const OnlineTunerOptions oo = onlineOptions(cfg);
  const VoParams params = namedParams("op2");
  Runtime rt(std::make_unique<RingSource>(ring, cam, o.fps, stall_at, o.stall_s), cam, withDetectionFloor(params, oo), ro);
  auto tuner = attachOnlineTuner(rt, params, oo);
  auto traj = std::make_shared<TrajectorySink>((dir / "traj.txt").string());
  auto stats = std::make_shared<StatsCsvSink>((dir / "stats.csv").string());
  auto memq = LcmBus::open("memq://");
  auto sub = std::make_unique<Subscriber>(memq);
  sub->slow_ms.store(slow_ms);
  auto pub_memq = std::make_shared<LcmPublisher>(memq, LcmChannels{});
  auto pub_file = std::make_shared<LcmPublisher>(LcmBus::open("file://" + (dir / "run.lcmlog").string() + "?mode=w"), LcmChannels{});
  auto sampler = std::make_shared<SamplerSink>();
  rt.addSink(traj);
  rt.addSink(stats);
  rt.addSink(std::make_shared<LcmSink>(pub_memq));
  rt.addSink(std::make_shared<LcmSink>(pub_file));
  rt.addSink(sampler);

  PhaseResult res;
  std::ofstream csv(dir / "samples.csv");
  csv << "minute,frames,dropped,p50_ms,p99_ms,max_ms,rss_mib,heap_used_mib,heap_free_mib,threads,lcm_msgs,jobs\n";
  std::atomic<bool> done{false};
  std::thread timer([&] {
    const auto t0 = Clock::now();
    uint64_t last_processed = 0, last_dropped = 0, last_msgs = 0;
    int k = 0;
    while (!done.load()) {
      const auto next = t0 + std::chrono::duration<double>(o.sample_s * (k + 1));
      while (!done.load() && Clock::now() < next && Clock::now() - t0 < std::chrono::duration<double>(seconds))
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const bool end = Clock::now() - t0 >= std::chrono::duration<double>(seconds);
      if (done.load()) break;
      ++k;
      SamplerSink::Interval iv = sampler->take();
      const double rss = rssMiB();
      res.rss.push_back(rss);
      const HeapSample heap = heapSample();
      const uint64_t msgs = sub->poses.load() + sub->odometry.load() + sub->tuning.load();
      char row[256];
      std::snprintf(row, sizeof row, "%5.1f  %6llu %6llu  %7.1f %7.1f %7.1f  %8.1f %7.1f %7.1f %4d  %8llu  %4llu", o.sample_s * k / 60.0,
                    static_cast<unsigned long long>(iv.processed - last_processed),
                    static_cast<unsigned long long>(iv.dropped - last_dropped), percentile(iv.ms, 0.5),
                    percentile(iv.ms, 0.99), iv.ms.empty() ? 0.0 : *std::max_element(iv.ms.begin(), iv.ms.end()), rss,
                    heap.used_mib, heap.free_mib, heap.threads, static_cast<unsigned long long>(msgs - last_msgs),
                    static_cast<unsigned long long>(tuner->counters().launched));
      if (table) std::printf("%s\n", row);
      std::string fields;
      for (std::istringstream in(row); in >> fields;) csv << fields << (in.peek() == EOF ? "" : ",");
      csv << "\n" << std::flush;
      std::fflush(stdout);
      last_processed = iv.processed;
      last_dropped = iv.dropped;
      last_msgs = msgs;
      if (end) {
        rt.requestStop();
        break;
      }
    }
  });
  res.summary = rt.run();
  done.store(true);
  timer.join();
  tuner->shutdown();
  res.jobs = tuner->counters().launched;
  pub_memq->flush(30);
  pub_file->flush(30);
  // Let the subscriber drain what memq still holds (a slow one may be far behind).
  sub->slow_ms.store(0);
  for (int i = 0; i < 600; ++i) {
    if (sub->odometry.load() >= res.summary.counters.processed) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  res.memq = pub_memq->stats();
  res.file = pub_file->stats();
  res.sub_poses = sub->poses.load();
  res.sub_odometry = sub->odometry.load();
  sub.reset();
  traj->close();
  stats->flush();
  res.traj_lines = static_cast<uint64_t>(countLines(dir / "traj.txt"));
  res.stats_rows = static_cast<uint64_t>(countLines(dir / "stats.csv")) - 1;  // header
  pub_file.reset();
  lcm::LogFile log((dir / "run.lcmlog").string(), "r");
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    ++res.log_events;
    if (ev->channel == "RGBDVO_ODOMETRY") ++res.log_odometry;
  }
  return res;
}

void printAccounting(const std::string& name, const PhaseResult& r) {
  const RunCounters& c = r.summary.counters;
  std::printf("%s: %llu captured, %llu processed, %llu dropped, %llu discarded at stop; trajectory %llu lines, stats %llu rows; "
              "memq subscriber %llu poses / %llu odometry (publisher: %llu queued, %llu dropped full); file log %llu odometry "
              "events of %llu (publisher: %llu dropped full, %llu errors); %llu tuning jobs\n",
              name.c_str(), static_cast<unsigned long long>(c.captured), static_cast<unsigned long long>(c.processed),
              static_cast<unsigned long long>(c.dropped), static_cast<unsigned long long>(c.discarded_at_stop),
              static_cast<unsigned long long>(r.traj_lines), static_cast<unsigned long long>(r.stats_rows),
              static_cast<unsigned long long>(r.sub_poses), static_cast<unsigned long long>(r.sub_odometry),
              static_cast<unsigned long long>(r.memq.queued), static_cast<unsigned long long>(r.memq.dropped_full),
              static_cast<unsigned long long>(r.log_odometry), static_cast<unsigned long long>(r.log_events),
              static_cast<unsigned long long>(r.file.dropped_full), static_cast<unsigned long long>(r.file.publish_errors),
              static_cast<unsigned long long>(r.jobs));
  const bool traj_ok = r.traj_lines == c.processed && r.stats_rows == c.processed;
  const bool memq_ok = r.sub_odometry + r.memq.dropped_full / 2 >= c.processed && r.sub_odometry <= c.processed;
  const bool file_ok = r.log_odometry + r.file.dropped_full / 2 == c.processed;
  std::printf("%s: every pose accounted for: trajectory/stats %s, memq %s, file log %s\n", name.c_str(), traj_ok ? "yes" : "NO",
              memq_ok ? "yes" : "NO", file_ok ? "yes" : "NO");
}

double slopePerHour(const std::vector<double>& rss, double sample_s, size_t from = 1) {
  // Least squares over samples from.. (the first includes warm-up: caches, tuner pools).
  if (rss.size() < from + 2) return 0;
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = from; i < rss.size(); ++i) {
    const double x = static_cast<double>(i) * sample_s / 3600.0, y = rss[i];
    n += 1, sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<std::string> args(argv + 1, argv + argc);
    if (cli::wantsHelp(args)) {
      std::cout << "usage: bench_soak [--minutes M] [--fps F] [--sample-s S] [--phase-s S] [--slow-ms MS] [--stall-s S]\n"
                   "                  [--scenario NAME --first N --count N] [--out DIR] [--no-phases]\n"
                   "(see the comment at the top of tools/bench/bench_soak.cpp)\n";
      return 0;
    }
    cli::Args a(args, {"no-phases"},
                {"minutes", "fps", "sample-s", "phase-s", "slow-ms", "stall-s", "scenario", "first", "count", "out"});
    Options o;
    o.minutes = a.getDouble("minutes", o.minutes);
    o.fps = a.getDouble("fps", o.fps);
    o.sample_s = a.getDouble("sample-s", o.sample_s);
    o.phase_s = a.getDouble("phase-s", o.phase_s);
    o.stall_s = a.getDouble("stall-s", o.stall_s);
    o.slow_ms = static_cast<int>(a.getInt("slow-ms", o.slow_ms, 0, 10000));
    o.scenario = a.get("scenario", o.scenario);
    o.first = static_cast<int>(a.getInt("first", o.first, 0, 100000));
    o.count = static_cast<int>(a.getInt("count", o.count, 2, 100000));
    o.out = a.get("out", (fs::temp_directory_path() / ("rgbdvo_soak_" + std::to_string(::getpid()))).string());
    o.phases = !a.flag("no-phases");
    if (!(o.fps > 0 && o.sample_s > 0 && o.minutes > 0)) throw cli::UsageError("--fps, --sample-s and --minutes must be > 0");

    SourceOptions so;
    so.frames = o.first + o.count;
    auto synth = makeSynthSource(o.scenario, so);
    const CameraIntrinsics cam = synth->camera();
    std::vector<Frame> ring;
    for (int i = 0; i < o.first + o.count; ++i) {
      SourceItem it = synth->next();
      if (it.kind != SourceItem::Kind::kFrame) throw std::runtime_error("synth ended early at frame " + std::to_string(i));
      if (i >= o.first) ring.push_back(std::move(it.frame));
    }
    synth.reset();
    std::printf("bench_soak: %s frames %d..%d as a ring, %.1f fps paced, %.1f min, samples every %.0f s, outputs in %s\n",
                o.scenario.c_str(), o.first, o.first + o.count - 1, o.fps, o.minutes, o.sample_s, o.out.c_str());
    std::printf("  min  frames   drop   p50ms   p99ms   maxms   RSS_MiB heapMiB freeMiB thr  lcm_msgs  jobs\n");
    const PhaseResult soak = runPhase("soak", ring, cam, o, o.minutes * 60, 0, 0, true);
    printAccounting("soak", soak);
    std::printf("soak: RSS first %.1f MiB, last %.1f MiB, slope %.2f MiB/hour (least squares over samples 2..%zu)\n",
                soak.rss.empty() ? 0 : soak.rss.front(), soak.rss.empty() ? 0 : soak.rss.back(), slopePerHour(soak.rss, o.sample_s),
                soak.rss.size());
    if (o.minutes > 20) {
      // Samples k = from+1.. are at minutes past (minutes - 20): the last 20 minutes.
      const size_t from = static_cast<size_t>(std::max(0.0, (o.minutes - 20.0) * 60.0 / o.sample_s));
      std::printf("soak: RSS slope over the last 20 minutes %.2f MiB/hour (samples %zu..%zu)\n",
                  slopePerHour(soak.rss, o.sample_s, from), from + 1, soak.rss.size());
    }
    if (o.phases) {
      Options p = o;
      p.sample_s = std::min(o.sample_s, o.phase_s / 3);
      std::printf("\nslow subscriber (%d ms per message), %.0f s:\n", o.slow_ms, o.phase_s);
      std::printf("  min  frames   drop   p50ms   p99ms   maxms   RSS_MiB heapMiB freeMiB thr  lcm_msgs  jobs\n");
      const PhaseResult slow = runPhase("slow_subscriber", ring, cam, p, o.phase_s, o.slow_ms, 0, true);
      printAccounting("slow subscriber", slow);
      std::printf("\nstalled source (%.0f s stall after %.0f s), %.0f s:\n", o.stall_s, o.phase_s / 3, o.phase_s + o.stall_s);
      std::printf("  min  frames   drop   p50ms   p99ms   maxms   RSS_MiB heapMiB freeMiB thr  lcm_msgs  jobs\n");
      const PhaseResult stall = runPhase("stalled_source", ring, cam, p, o.phase_s + o.stall_s, 0,
                                         static_cast<uint64_t>(o.fps * o.phase_s / 3), true);
      printAccounting("stalled source", stall);
    }
    return 0;
  } catch (const cli::UsageError& e) {
    std::cerr << "bench_soak: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_soak: error: " << e.what() << "\n";
    return 1;
  }
}
#else
#include <cstdio>
int main() {
  std::puts("bench_soak: this build has no LCM (configure with -DRGBDVO_WITH_LCM=ON)");
  return 0;
}
#endif
