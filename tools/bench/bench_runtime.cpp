// bench_runtime: what LCM publishing costs the VO thread, and the runtime's throughput.
//
// For each TUM folder it runs the whole runtime (capture thread reading PNGs, VO thread, sinks:
// trajectory + stats files) with LCM publishing off and on, alternating, `--reps` times each,
// and prints per configuration:
//   - VO-thread latency per frame (Odometry::process + hooks + sinks; median, p99),
//   - the time the LCM sink itself spends on the VO thread per frame (median, p99, max),
//   - throughput in frames per second (processed / wall time),
// as medians over repetitions with their min..max spread. It also times LcmPublisher::publishFrame
// alone, 20000 calls against a live subscriber, to show the caller's cost without the VO.
//
// Usage: bench_runtime [--data DIR] [--reps N] [--frames N] [--lcm URL] [--params P]
//   --lcm defaults to memq:// with an in-process subscriber thread draining it. For udpm, run it
//   inside a private namespace only:
//   unshare -rn sh -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo &&
//                      build/bin/bench_runtime --lcm "udpm://239.255.76.67:7667?ttl=0"'
#ifdef RGBDVO_HAVE_LCM
#include "config/config.hpp"
#include "drivers/frame_source.hpp"
#include "lcm/bus.hpp"
#include "tools/app/cli.hpp"
#include "tools/app/report.hpp"
#include "tools/app/runtime.hpp"
#include "tools/app/sinks.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <algorithm>
#include <sstream>
#include <thread>
#include <unistd.h>

using namespace rgbdvo;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// Times another sink's onFrame on the VO thread.
class TimedSink : public Sink {
 public:
  explicit TimedSink(std::shared_ptr<Sink> inner) : inner_(std::move(inner)) {}
  void onFrame(const FrameResult& r, const RunCounters& c) override {
    const auto t0 = Clock::now();
    inner_->onFrame(r, c);
    ms_.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  void onTuningEvent(const TuningEvent& e) override { inner_->onTuningEvent(e); }
  void flush() override { inner_->flush(); }
  const std::vector<double>& ms() const { return ms_; }

 private:
  std::shared_ptr<Sink> inner_;
  std::vector<double> ms_;
};

struct RunFigures {
  double vo_median_ms = 0, vo_p99_ms = 0;        // VO-thread time per frame
  double lcm_median_ms = 0, lcm_p99_ms = 0, lcm_max_ms = 0;  // LCM sink's share (0 when off)
  double fps = 0;
  uint64_t processed = 0, published = 0, lcm_dropped = 0;
};

RunFigures runOnce(const std::string& dir, const VoParams& params, int frames, const std::string& url, bool lcm_on,
                   const fs::path& tmp) {
  SourceOptions so;
  so.frames = frames;
  auto source = openSource("tum:" + dir, so);
  const CameraIntrinsics cam = source->camera();
  RuntimeOptions ro;
  ro.max_frames = static_cast<uint64_t>(frames);
  Runtime rt(std::move(source), cam, params, ro);
  rt.addSink(std::make_shared<TrajectorySink>((tmp / "traj.txt").string()));
  rt.addSink(std::make_shared<StatsCsvSink>((tmp / "stats.csv").string()));
  std::shared_ptr<LcmBus> bus;
  std::shared_ptr<LcmPublisher> pub;
  std::shared_ptr<TimedSink> timed;
  std::unique_ptr<LcmListener> listener;
  std::atomic<bool> listening{true};
  std::thread sub;
  if (lcm_on) {
    bus = LcmBus::open(url);
    pub = std::make_shared<LcmPublisher>(bus, LcmChannels{});
    timed = std::make_shared<TimedSink>(std::make_shared<LcmSink>(pub));
    rt.addSink(timed);
    if (bus->provider() == "memq") {
      listener = std::make_unique<LcmListener>(bus, LcmChannels{});
      sub = std::thread([&] {
        while (listening.load()) listener->handle(20);
      });
    }
  }
  const RunSummary s = rt.run();
  RunFigures f;
  std::vector<double> vo;
  for (const auto& t : s.vo_timing) vo.push_back(t.total_ms);
  f.vo_median_ms = quantile(vo, 0.5);
  f.vo_p99_ms = quantile(vo, 0.99);
  f.fps = s.wall_s > 0 ? static_cast<double>(s.counters.processed) / s.wall_s : 0;
  f.processed = s.counters.processed;
  if (timed) {
    f.lcm_median_ms = quantile(timed->ms(), 0.5);
    f.lcm_p99_ms = quantile(timed->ms(), 0.99);
    f.lcm_max_ms = quantile(timed->ms(), 1.0);
    const PublisherStats ps = pub->stats();
    f.published = ps.published;
    f.lcm_dropped = ps.dropped_full;
  }
  listening.store(false);
  if (sub.joinable()) sub.join();
  if (s.failed) throw std::runtime_error(s.failure);
  return f;
}

struct Spread {
  double med = 0, lo = 0, hi = 0;
};
Spread spread(std::vector<double> v) {
  Spread s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.med = v[v.size() / 2];
  s.lo = v.front();
  s.hi = v.back();
  return s;
}
std::string fmt(const Spread& s, int prec = 3) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(prec) << s.med << " [" << s.lo << ".." << s.hi << "]";
  return os.str();
}

void benchPublisherAlone(const std::string& url) {
  auto bus = LcmBus::open(url);
  LcmListener listener(bus, LcmChannels{});
  std::atomic<bool> listening{true};
  std::thread sub([&] {
    while (listening.load()) listener.handle(20);
  });
  LcmPublisher pub(bus, LcmChannels{});
  std::vector<double> us;
  const int n = 20000;
  us.reserve(n);
  FrameResult r;
  for (int i = 0; i < n; ++i) {
    r.seq = static_cast<uint64_t>(i);
    r.utime = 1000000 + i * 33333LL;
    const auto t0 = Clock::now();
    pub.publishFrame(r, 0, 0);
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    // 1 kHz: far above a camera's rate, well below what the sender can do.
    std::this_thread::sleep_for(std::chrono::microseconds(1000));
    if (i == n / 10) std::cout << "  (publishFrame alone: running " << n << " calls at ~1 kHz ...)\n" << std::flush;
  }
  pub.flush(5);
  listening.store(false);
  sub.join();
  const PublisherStats ps = pub.stats();
  std::cout << std::fixed << std::setprecision(2) << "publishFrame alone on " << url << ": median " << quantile(us, 0.5)
            << " us, p99 " << quantile(us, 0.99) << " us, max " << quantile(us, 1.0) << " us over " << n
            << " calls; published " << ps.published << ", dropped " << ps.dropped_full << ", received "
            << listener.stats().n_odometry << " odometry\n";
}

}  // namespace

int main(int argc, char** argv) {
  try {
    cli::Args a(std::vector<std::string>(argv + 1, argv + argc), {}, {"data", "reps", "frames", "lcm", "params"});
    const std::string data = a.get("data", (fs::path(configDir()) / ".." / ".." / "shared" / "data").lexically_normal().string());
    const int reps = static_cast<int>(a.getInt("reps", 3));
    const int frames = static_cast<int>(a.getInt("frames", 0));
    const std::string url = a.get("lcm", "memq://");
    const VoParams params = resolveParams(a.get("params", kDefaultParams));
    const fs::path tmp = fs::temp_directory_path() / ("bench_runtime_" + std::to_string(::getpid()));
    fs::create_directories(tmp);
    std::cout << "bench_runtime: LCM " << url << ", params " << a.get("params", kDefaultParams) << ", " << reps
              << " repetitions of off/on, alternating; figures: median [min..max] over repetitions\n";
    for (const std::string name : {"tum_fr1_xyz", "tum_fr1_rpy"}) {
      const fs::path dir = fs::path(data) / name;
      if (!fs::exists(dir)) {
        std::cout << name << ": skipped (" << dir.string() << " not found)\n";
        continue;
      }
      std::vector<RunFigures> off, on;
      for (int r = 0; r < reps; ++r) {
        off.push_back(runOnce(dir.string(), params, frames, url, false, tmp));
        on.push_back(runOnce(dir.string(), params, frames, url, true, tmp));
      }
      auto col = [](const std::vector<RunFigures>& v, double RunFigures::*m) {
        std::vector<double> out;
        for (const auto& f : v) out.push_back(f.*m);
        return spread(out);
      };
      std::vector<double> added_p99;
      for (int r = 0; r < reps; ++r) added_p99.push_back(on[r].vo_p99_ms - off[r].vo_p99_ms);
      std::cout << name << " (" << off[0].processed << " frames):\n"
                << "  LCM off: VO thread per frame median " << fmt(col(off, &RunFigures::vo_median_ms), 2) << " ms, p99 "
                << fmt(col(off, &RunFigures::vo_p99_ms), 2) << " ms; throughput " << fmt(col(off, &RunFigures::fps), 1)
                << " fps\n"
                << "  LCM on:  VO thread per frame median " << fmt(col(on, &RunFigures::vo_median_ms), 2) << " ms, p99 "
                << fmt(col(on, &RunFigures::vo_p99_ms), 2) << " ms; throughput " << fmt(col(on, &RunFigures::fps), 1)
                << " fps\n"
                << "  LCM sink on the VO thread per frame: median " << fmt(col(on, &RunFigures::lcm_median_ms), 4)
                << " ms, p99 " << fmt(col(on, &RunFigures::lcm_p99_ms), 4) << " ms, max "
                << fmt(col(on, &RunFigures::lcm_max_ms), 4) << " ms (target: <= 0.5 ms added at p99)\n"
                << "  p99(on) - p99(off) of the whole VO-thread time: " << fmt(spread(added_p99), 2)
                << " ms (dominated by the VO's own jitter)\n"
                << "  published " << on[0].published << " messages, " << on[0].lcm_dropped << " dropped (first on-run)\n"
                << std::flush;
    }
    benchPublisherAlone(url);
    fs::remove_all(tmp);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_runtime: error: " << e.what() << "\n";
    return 1;
  }
}
#else
#include <cstdio>
int main() {
  std::puts("bench_runtime: this build has no LCM (configure with -DRGBDVO_WITH_LCM=ON)");
  return 0;
}
#endif
