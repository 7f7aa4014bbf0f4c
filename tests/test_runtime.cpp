// The real-time loop: ordering, drop-oldest under overload with flat memory, bad frames,
// failures, stop, pending parameters and tuning events, pacing, and `rgbdvo run` end to end.
#include "fake_source.hpp"
#include "test_support.hpp"
#include "tools/app/runtime.hpp"
#include "tools/app/sinks.hpp"

#include <chrono>
#include <csignal>
#include <fstream>
#include <sstream>
#include <mutex>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

using namespace rgbdvo;
using namespace rgbdvo::test;

namespace {

struct RecordingSink : Sink {
  std::vector<uint64_t> seqs;
  std::vector<int> versions;
  std::vector<RunCounters> counters;
  std::vector<std::string> warnings;
  std::vector<TuningEvent> events;
  std::thread::id frame_thread, event_thread;
  int flushes = 0;
  std::function<void(const FrameResult&)> on_frame;
  void onFrame(const FrameResult& r, const RunCounters& c) override {
    seqs.push_back(r.seq);
    versions.push_back(r.params_version);
    counters.push_back(c);
    frame_thread = std::this_thread::get_id();
    if (on_frame) on_frame(r);
  }
  void onTuningEvent(const TuningEvent& e) override {
    events.push_back(e);
    event_thread = std::this_thread::get_id();
  }
  void onWarning(const std::string& m) override { warnings.push_back(m); }
  void flush() override { ++flushes; }
};

// Fields of a CSV line (quotes respected).
size_t csvFields(const std::string& line) {
  size_t n = 1;
  bool quoted = false;
  for (char ch : line) {
    if (ch == '"') quoted = !quoted;
    else if (ch == ',' && !quoted) ++n;
  }
  return n;
}

long rssKb() {
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

std::unique_ptr<FrameSource> fake(FakeSourceOptions o, std::atomic<uint64_t>* produced = nullptr) {
  return std::make_unique<FakeSource>(std::move(o), produced);
}

}  // namespace

TEST_CASE("Replay without pacing processes every frame in order and drops none") {
  FakeSourceOptions o;
  o.frames = 40;
  RuntimeOptions ro;
  ro.queue_capacity = 2;
  Runtime rt(fake(o), o.camera, VoParams{}, ro);
  auto sink = std::make_shared<RecordingSink>();
  rt.addSink(sink);
  // A slow VO thread must not make a non-live replay lose frames: capture waits for room.
  rt.addFrameHook([](const FrameResult&, const FrameFeatures*, const Frame&) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  });
  const RunSummary s = rt.run();
  REQUIRE(sink->seqs.size() == 40);
  for (size_t i = 0; i < sink->seqs.size(); ++i) CHECK(sink->seqs[i] == i);
  CHECK(s.counters.dropped == 0);
  CHECK(s.counters.processed == 40);
  CHECK(s.counters.captured == 40);
  CHECK_FALSE(s.failed);
  CHECK_FALSE(s.stopped);
  CHECK(sink->flushes == 1);
  uint64_t by_status = 0;
  for (const auto& [st, n] : s.by_status) by_status += n;
  CHECK(by_status == 40);
  CHECK(s.stage_times.size() == 40);
}

TEST_CASE("A live source faster than the VO loses the oldest frames, counts them, and memory stays flat") {
  std::atomic<uint64_t> produced{0};
  FakeSourceOptions o;
  o.frames = 2000;
  o.live = true;
  o.camera.width = 640;  // 1.2 MB per frame: an unbounded queue would grow by gigabytes
  o.camera.height = 480;
  o.camera.cx = 319.5;
  o.camera.cy = 239.5;
  o.camera.fx = o.camera.fy = 525;
  RuntimeOptions ro;
  ro.queue_capacity = 4;
  Runtime rt(fake(o, &produced), o.camera, VoParams{}, ro);
  auto sink = std::make_shared<RecordingSink>();
  long rss_early = 0, rss_max = 0;
  sink->on_frame = [&](const FrameResult&) {
    const long r = rssKb();
    if (sink->seqs.size() == 5) rss_early = r;
    rss_max = std::max(rss_max, r);
  };
  rt.addSink(sink);
  rt.addFrameHook([](const FrameResult&, const FrameFeatures*, const Frame&) {
    std::this_thread::sleep_for(std::chrono::milliseconds(3));
  });
  const RunSummary s = rt.run();
  INFO("processed " << s.counters.processed << " dropped " << s.counters.dropped << " rss early " << rss_early
                    << " kB, max " << rss_max << " kB");
  CHECK(produced.load() == 2000);
  CHECK(s.counters.captured == 2000);
  CHECK(s.counters.dropped > 0);
  // Every captured frame is accounted for: processed or dropped (nothing vanishes silently).
  CHECK(s.counters.processed + s.counters.dropped + s.counters.discarded_at_stop == s.counters.captured);
  CHECK(sink->seqs.size() == s.counters.processed);
  for (size_t i = 1; i < sink->seqs.size(); ++i) REQUIRE(sink->seqs[i] > sink->seqs[i - 1]);
  // Drop-oldest keeps the newest: the last frame of the stream is always processed.
  CHECK(sink->seqs.back() == 1999);
  // The dropped count handed to sinks is a running total that ends at the summary's.
  CHECK(sink->counters.back().dropped <= s.counters.dropped);
  // Bounded queue: growth far below one second of 30 fps frames (36 MB), let alone 2000 (2.4 GB).
  REQUIRE(rss_early > 0);
  CHECK(rss_max - rss_early < 40 * 1024);
}

TEST_CASE("Bad frames are counted, reported once each, and skipped while the stream goes on") {
  FakeSourceOptions o;
  o.frames = 20;
  o.bad = {3, 11};
  Runtime rt(fake(o), o.camera, VoParams{}, {});
  auto sink = std::make_shared<RecordingSink>();
  rt.addSink(sink);
  const RunSummary s = rt.run();
  CHECK(s.counters.skipped == 2);
  CHECK(s.counters.processed == 18);
  REQUIRE(sink->warnings.size() == 2);
  CHECK(sink->warnings[0].find("depth_3.png: corrupt PNG") != std::string::npos);
  CHECK(sink->warnings[1].find("depth_11.png") != std::string::npos);
  CHECK(std::find(sink->seqs.begin(), sink->seqs.end(), 3u) == sink->seqs.end());
  CHECK(sink->seqs.back() == 19);
  CHECK(sink->counters.back().skipped == 2);
  CHECK_FALSE(s.failed);
}

TEST_CASE("A failing source stops the run cleanly with its message, after flushing the sinks") {
  FakeSourceOptions o;
  o.frames = 50;
  o.fail_at = 7;
  Runtime rt(fake(o), o.camera, VoParams{}, {});
  auto sink = std::make_shared<RecordingSink>();
  rt.addSink(sink);
  const RunSummary s = rt.run();
  CHECK(s.failed);
  CHECK(s.failure == "fake: device gone at frame 7");
  CHECK(s.counters.processed == 7);  // every frame before the failure
  CHECK(sink->flushes == 1);
}

TEST_CASE("requestStop finishes the frame in hand, discards the queue, and flushes every sink") {
  FakeSourceOptions o;
  o.frames = 0;  // endless
  o.live = true;
  Runtime rt(fake(o), o.camera, VoParams{}, {});
  auto sink = std::make_shared<RecordingSink>();
  auto sink2 = std::make_shared<RecordingSink>();
  uint64_t stop_seq = 0;
  sink->on_frame = [&](const FrameResult& r) {
    if (sink->seqs.size() == 10) {
      stop_seq = r.seq;
      // From another thread, as the signal watcher would.
      std::thread([&rt] { rt.requestStop(); }).join();
    }
  };
  rt.addSink(sink);
  rt.addSink(sink2);
  const RunSummary s = rt.run();
  CHECK(s.stopped);
  CHECK_FALSE(s.failed);
  // The frame in hand (the one that requested the stop) reached every sink; nothing after it.
  CHECK(sink->seqs.size() == 10);
  REQUIRE(sink2->seqs.size() == 10);
  CHECK(sink2->seqs.back() == stop_seq);
  CHECK(sink->flushes == 1);
  CHECK(sink2->flushes == 1);
}

TEST_CASE("Pending parameters are applied between frames, and invalid ones are rejected and counted") {
  FakeSourceOptions o;
  o.frames = 30;
  Runtime rt(fake(o), o.camera, VoParams{}, {});
  auto sink = std::make_shared<RecordingSink>();
  rt.addSink(sink);
  rt.addFrameHook([&rt](const FrameResult& r, const FrameFeatures*, const Frame&) {
    if (r.seq == 9) {
      auto p = std::make_shared<VoParams>();
      p->d_e1_m = 0.05;
      std::thread([&rt, p] { rt.setPendingParams(p); }).join();
    }
    if (r.seq == 19) {
      auto bad = std::make_shared<VoParams>();
      bad->gamma_o1 = 1.7;  // outside [0, 1]
      rt.setPendingParams(bad);
    }
  });
  const RunSummary s = rt.run();
  REQUIRE(sink->versions.size() == 30);
  const int v0 = sink->versions[0];
  for (size_t i = 0; i <= 9; ++i) CHECK(sink->versions[i] == v0);
  for (size_t i = 10; i < 30; ++i) CHECK(sink->versions[i] == v0 + 1);
  CHECK(rt.odometry().params().d_e1_m == 0.05);
  CHECK(s.counters.params_applied == 1);
  CHECK(s.counters.params_rejected == 1);
  REQUIRE(sink->warnings.size() == 1);
  CHECK(sink->warnings[0].find("gamma_o1") != std::string::npos);
}

TEST_CASE("The frame hook sees each result with the odometry's reference features, on the VO thread") {
  FakeSourceOptions o;
  o.frames = 6;
  Runtime rt(fake(o), o.camera, VoParams{}, {});
  auto sink = std::make_shared<RecordingSink>();
  rt.addSink(sink);
  std::vector<uint64_t> hook_seqs;
  int with_features = 0;
  std::thread::id hook_thread;
  rt.addFrameHook([&](const FrameResult& r, const FrameFeatures* f, const Frame& frame) {
    hook_seqs.push_back(r.seq);
    CHECK(frame.seq == r.seq);
    if (f) ++with_features;
    if (f) CHECK(f->seq <= r.seq);
    hook_thread = std::this_thread::get_id();
  });
  rt.run();
  CHECK(hook_seqs == std::vector<uint64_t>{0, 1, 2, 3, 4, 5});
  CHECK(with_features >= 1);  // the first frame with features becomes the reference
  CHECK(hook_thread == sink->frame_thread);
  CHECK(hook_thread != std::this_thread::get_id());
}

TEST_CASE("Tuning events posted from another thread reach sinks and event sinks on the VO thread") {
  FakeSourceOptions o;
  o.frames = 20;
  Runtime rt(fake(o), o.camera, VoParams{}, {});
  auto sink = std::make_shared<RecordingSink>();
  struct Events : TuningEventSink {
    std::vector<int64_t> jobs;
    void onTuningEvent(const TuningEvent& e) override { jobs.push_back(e.job_id); }
  };
  auto events = std::make_shared<Events>();
  rt.addSink(sink);
  rt.addTuningEventSink(events);
  rt.addFrameHook([&rt](const FrameResult& r, const FrameFeatures*, const Frame&) {
    if (r.seq == 4 || r.seq == 12)
      std::thread([&rt, seq = r.seq] {
        TuningEvent e;
        e.kind = seq == 4 ? TuningEvent::Kind::kStarted : TuningEvent::Kind::kFinished;
        e.job_id = static_cast<int64_t>(seq);
        e.trigger_seq = seq;
        rt.postTuningEvent(e);
      }).join();
  });
  rt.run();
  REQUIRE(sink->events.size() == 2);
  CHECK(sink->events[0].kind == TuningEvent::Kind::kStarted);
  CHECK(sink->events[1].kind == TuningEvent::Kind::kFinished);
  CHECK(events->jobs == std::vector<int64_t>{4, 12});
  CHECK(sink->event_thread == sink->frame_thread);
}

TEST_CASE("Realtime replay is paced at the recorded rate") {
  FakeSourceOptions o;
  o.frames = 11;
  o.period_us = 40'000;  // 10 intervals = 0.4 s of recording
  RuntimeOptions ro;
  ro.realtime = true;
  Runtime rt(fake(o), o.camera, VoParams{}, ro);
  auto sink = std::make_shared<RecordingSink>();
  rt.addSink(sink);
  const RunSummary s = rt.run();
  CHECK(sink->seqs.size() + s.counters.dropped == 11);
  CHECK(s.wall_s >= 0.39);  // never faster than the recording (an upper bound would be a timing test)
}

TEST_CASE("Runtime rejects a null source and a zero queue capacity with a message") {
  CHECK_THROWS_WITH(Runtime(nullptr, smallCamera(), VoParams{}, {}), Catch::Contains("null frame source"));
  RuntimeOptions ro;
  ro.queue_capacity = 0;
  CHECK_THROWS_WITH(Runtime(fake({}), smallCamera(), VoParams{}, ro), Catch::Contains("queue_capacity = 0"));
}

TEST_CASE("Trajectory and stats sinks write one flushed line per frame with every result field") {
  const auto dir = tempDir("sinks");
  FakeSourceOptions o;
  o.frames = 12;
  o.bad = {5};
  Runtime rt(fake(o), o.camera, VoParams{}, {});
  rt.addSink(std::make_shared<TrajectorySink>((dir / "traj.txt").string()));
  rt.addSink(std::make_shared<StatsCsvSink>((dir / "stats.csv").string()));
  rt.run();
  std::ifstream t(dir / "traj.txt");
  int traj_lines = 0;
  for (std::string line; std::getline(t, line);)
    if (!line.empty() && line[0] != '#') ++traj_lines;
  CHECK(traj_lines == 11);
  std::ifstream c(dir / "stats.csv");
  std::string header;
  std::getline(c, header);
  CHECK(header == StatsCsvSink::header());
  const size_t cols = csvFields(header);
  for (const char* col : {"seq", "status", "n_loop2", "params_version", "t_detect_ms", "t_total_ms", "dropped"})
    CHECK(header.find(col) != std::string::npos);
  // The covariance columns come last, after the older ones.
  const std::string cov_cols = ",cov_valid,sigma_tx_m,sigma_ty_m,sigma_tz_m,sigma_rx_rad,sigma_ry_rad,sigma_rz_rad";
  CHECK(header.size() > cov_cols.size());
  CHECK(header.compare(header.size() - cov_cols.size(), cov_cols.size(), cov_cols) == 0);
  CHECK(header.find("captured,processed,dropped,skipped,cov_valid") != std::string::npos);
  int rows = 0, warnings = 0, with_cov = 0;
  for (std::string line; std::getline(c, line);) {
    if (line.rfind("# warning", 0) == 0) {
      ++warnings;
      continue;
    }
    CHECK(csvFields(line) == cols);
    ++rows;
    // SUCCESS rows (keyframe method) carry 6 positive sigmas.
    if (line.find(",SUCCESS,") != std::string::npos) {
      std::vector<std::string> f;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      REQUIRE(f.size() >= 7);
      CHECK(f[f.size() - 7] == "1");
      for (size_t k = f.size() - 6; k < f.size(); ++k) CHECK(std::stod(f[k]) > 0);
      ++with_cov;
    }
  }
  CHECK(with_cov > 0);
  CHECK(rows == 11);
  CHECK(warnings == 1);
  CHECK_THROWS_WITH(TrajectorySink("/nonexistent-dir/x.txt"), Catch::Contains("/nonexistent-dir/x.txt"));
  CHECK_THROWS_WITH(StatsCsvSink("/nonexistent-dir/s.csv"), Catch::Contains("/nonexistent-dir/s.csv"));
}

TEST_CASE("rgbdvo run stops on SIGINT with exit 0 and a trajectory line for every processed frame") {
  const auto dir = tempDir("sigint");
  writeSmallTumFolder(dir / "tum", 300);
  const std::string src = "tum:" + (dir / "tum").string();
  const std::string traj = (dir / "traj.txt").string(), out = (dir / "out.txt").string();
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    if (!freopen(out.c_str(), "w", stdout)) _exit(99);
    // Paced replay of 300 frames (10 s at 30 Hz): longer than the test waits.
    execl(binPath("rgbdvo").c_str(), "rgbdvo", "run", "--source", src.c_str(), "--realtime",
          "--trajectory", traj.c_str(), "--quiet", static_cast<char*>(nullptr));
    _exit(98);
  }
  std::this_thread::sleep_for(std::chrono::seconds(3));
  kill(pid, SIGINT);
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  std::ifstream o(out);
  std::string text((std::istreambuf_iterator<char>(o)), std::istreambuf_iterator<char>());
  INFO(text);
  const auto p = text.find("frames:     ");
  REQUIRE(p != std::string::npos);
  const long processed = std::stol(text.substr(p + 12));
  CHECK(processed > 0);
  CHECK(processed < 300);
  std::ifstream t(traj);
  long lines = 0;
  for (std::string line; std::getline(t, line);)
    if (!line.empty() && line[0] != '#') ++lines;
  CHECK(lines == processed);
}

TEST_CASE("rgbdvo run counts and skips a corrupt frame with a warning naming the file, and exits 0") {
  const auto dir = tempDir("run_badframe");
  writeSmallTumFolder(dir / "tum", 12);
  // Corrupt the 6th depth image (sorted by stamp, as listed).
  std::vector<std::filesystem::path> depths;
  for (const auto& e : std::filesystem::directory_iterator(dir / "tum" / "depth")) depths.push_back(e.path());
  std::sort(depths.begin(), depths.end());
  REQUIRE(depths.size() == 12);
  std::ofstream(depths[5], std::ios::trunc) << "not a png";
  const std::string traj = (dir / "traj.txt").string(), stats = (dir / "stats.csv").string();
  const std::string cmd = binPath("rgbdvo") + " run --source tum:" + (dir / "tum").string() + " --trajectory " + traj +
                          " --stats " + stats + " --quiet > " + (dir / "out.txt").string() + " 2> " + (dir / "err.txt").string();
  const int st = std::system(cmd.c_str());
  REQUIRE(WIFEXITED(st));
  CHECK(WEXITSTATUS(st) == 0);
  std::ifstream o(dir / "out.txt"), e(dir / "err.txt");
  const std::string out((std::istreambuf_iterator<char>(o)), std::istreambuf_iterator<char>());
  const std::string err((std::istreambuf_iterator<char>(e)), std::istreambuf_iterator<char>());
  INFO(out << "\n--- stderr:\n" << err);
  CHECK(out.find("frames:     11 processed of 12 captured") != std::string::npos);
  CHECK(out.find("1 skipped (bad input)") != std::string::npos);
  CHECK(err.find("warning: skipped bad frame: ") != std::string::npos);
  CHECK(err.find(depths[5].filename().string()) != std::string::npos);
  std::ifstream t(traj);
  int lines = 0;
  for (std::string line; std::getline(t, line);)
    if (!line.empty() && line[0] != '#') ++lines;
  CHECK(lines == 11);
}
