#include "tools/app/runtime.hpp"
#include "core/stopwatch.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <deque>
#include <future>
#include <optional>
#include <cerrno>
#include <unistd.h>
#include <random>
#include <stdexcept>
#include <thread>

namespace rgbdvo {

namespace {
using Clock = std::chrono::steady_clock;
// Timing samples kept for the summary: beyond this, reservoir sampling keeps the memory of a
// long live run flat while the medians stay representative.
constexpr size_t kMaxTimingSamples = 20000;
}  // namespace

// ----------------------------------------------------------------------------------- the queue

struct Runtime::Queue {
  enum class Kind { kFrame, kBad, kEnd, kFailed };
  struct Item {
    Kind kind = Kind::kEnd;
    Frame frame;
    std::string error;
    std::chrono::steady_clock::time_point captured{};  ///< when the source delivered it (paced: its due time)
    int64_t host_utime = 0;  ///< the same instant on the host's wall clock, microseconds since the epoch (FrameResult::host_utime)
  };

  explicit Queue(size_t cap) : capacity(cap) {}

  /// Frame or bad-frame notice. drop_oldest: evict the oldest queued item when full (counted);
  /// else wait for room (or a stop).
  void push(Item&& it, bool drop_oldest) {
    std::unique_lock<std::mutex> lk(mu);
    if (drop_oldest) {
      while (items.size() >= capacity) {
        // The oldest item is never a sentinel: a sentinel is the last thing ever pushed.
        if (items.front().kind == Kind::kFrame) dropped.fetch_add(1);
        items.pop_front();
      }
    } else {
      not_full.wait(lk, [&] { return items.size() < capacity || stopping; });
      if (stopping) return;
    }
    items.push_back(std::move(it));
    lk.unlock();
    not_empty.notify_one();
  }

  /// End-of-stream sentinel (kEnd / kFailed): never dropped, never waits.
  void pushSentinel(Item&& it) {
    {
      std::lock_guard<std::mutex> lk(mu);
      items.push_back(std::move(it));
    }
    not_empty.notify_one();
  }

  /// Waits for an item or a poke. Returns nullopt when poked (or stopping) with nothing queued.
  std::optional<Item> pop() {
    std::unique_lock<std::mutex> lk(mu);
    not_empty.wait(lk, [&] { return !items.empty() || poked || stopping; });
    poked = false;
    if (items.empty()) return std::nullopt;
    Item it = std::move(items.front());
    items.pop_front();
    lk.unlock();
    not_full.notify_one();
    return it;
  }

  /// Wakes the consumer (pending parameters or events to handle).
  void poke() {
    {
      std::lock_guard<std::mutex> lk(mu);
      poked = true;
    }
    not_empty.notify_all();
  }

  void stop() {
    {
      std::lock_guard<std::mutex> lk(mu);
      stopping = true;
    }
    not_empty.notify_all();
    not_full.notify_all();
    sleep_cv.notify_all();
  }

  /// Sleeps until `t` or a stop. Returns false when stopped.
  bool sleepUntil(Clock::time_point t) {
    std::unique_lock<std::mutex> lk(mu);
    return !sleep_cv.wait_until(lk, t, [&] { return stopping; });
  }

  /// Removes everything; returns the number of frames removed.
  uint64_t clear() {
    std::lock_guard<std::mutex> lk(mu);
    uint64_t n = 0;
    for (const Item& it : items) n += it.kind == Kind::kFrame;
    items.clear();
    not_full.notify_all();
    return n;
  }

  const size_t capacity;
  std::mutex mu;
  std::condition_variable not_empty, not_full, sleep_cv;
  std::deque<Item> items;
  bool poked = false;
  bool stopping = false;
  std::atomic<uint64_t> dropped{0};
};

// ------------------------------------------------------------------------------------- summary

StageTimesMs RunSummary::medianStages() const {
  StageTimesMs m;
  if (stage_times.empty()) return m;
  auto med = [&](double StageTimesMs::*f) {
    std::vector<double> v;
    v.reserve(stage_times.size());
    for (const auto& s : stage_times) v.push_back(s.*f);
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  m.detect = med(&StageTimesMs::detect);
  m.depth = med(&StageTimesMs::depth);
  m.match = med(&StageTimesMs::match);
  m.ransac1 = med(&StageTimesMs::ransac1);
  m.ransac2 = med(&StageTimesMs::ransac2);
  m.refine = med(&StageTimesMs::refine);
  m.total = med(&StageTimesMs::total);
  return m;
}

// ------------------------------------------------------------------------------------- runtime

Runtime::Runtime(std::unique_ptr<FrameSource> source, const CameraIntrinsics& camera, const VoParams& params,
                 RuntimeOptions options)
    : source_(std::move(source)), camera_(camera), opt_(options) {
  if (!source_) throw std::invalid_argument("Runtime: null frame source");
  if (opt_.queue_capacity < 1)
    throw std::invalid_argument("queue_capacity = " + std::to_string(opt_.queue_capacity) + ": must be >= 1");
  odometry_ = std::make_unique<Odometry>(camera_, params);
  queue_ = std::make_unique<Queue>(opt_.queue_capacity);
}

Runtime::~Runtime() = default;

void Runtime::addSink(std::shared_ptr<Sink> sink) {
  if (sink) sinks_.push_back(std::move(sink));
}
void Runtime::addFrameHook(FrameHook hook) {
  if (hook) hooks_.push_back(std::move(hook));
}
void Runtime::addStopHook(std::function<void()> hook) {
  if (hook) stop_hooks_.push_back(std::move(hook));
}
void Runtime::addTuningEventSink(std::shared_ptr<TuningEventSink> sink) {
  if (sink) event_sinks_.push_back(std::move(sink));
}

void Runtime::requestStop() {
  if (!stop_.exchange(true)) queue_->stop();
}

bool Runtime::setPendingParams(std::shared_ptr<const VoParams> p) {
  bool replaced;
  {
    std::lock_guard<std::mutex> lk(pending_mu_);
    replaced = pending_ != nullptr;
    pending_ = std::move(p);
  }
  queue_->poke();
  return replaced;
}

void Runtime::postTuningEvent(TuningEvent e) {
  {
    std::lock_guard<std::mutex> lk(pending_mu_);
    events_.push_back(std::move(e));
  }
  queue_->poke();
}

void Runtime::captureLoop() {
  const bool drop = opt_.overflow == OverflowPolicy::kDropOldest ||
                    (opt_.overflow == OverflowPolicy::kAuto && (source_->isLive() || opt_.realtime));
  const bool pace = opt_.realtime && !source_->isLive();
  bool have_t0 = false;
  int64_t utime0 = 0;
  Clock::time_point wall0;
  uint64_t n = 0;
  for (;;) {
    if (stop_.load()) break;
    if (opt_.max_frames > 0 && n >= opt_.max_frames) break;
    SourceItem si;
    try {
      si = source_->next();
    } catch (const std::exception& e) {
      si.kind = SourceItem::Kind::kFailed;
      si.error = e.what();
    }
    if (si.kind == SourceItem::Kind::kEnd) break;
    if (si.kind == SourceItem::Kind::kFailed) {
      Queue::Item it;
      it.kind = Queue::Kind::kFailed;
      it.error = si.error.empty() ? "source failed" : si.error;
      queue_->pushSentinel(std::move(it));
      return;
    }
    ++n;
    captured_.store(n);
    Queue::Item it;
    if (si.kind == SourceItem::Kind::kBadFrame) {
      it.kind = Queue::Kind::kBad;
      it.error = si.error;
    } else {
      it.kind = Queue::Kind::kFrame;
      if (pace) {
        if (!have_t0) {
          have_t0 = true;
          utime0 = si.frame.utime;
          wall0 = Clock::now();
        } else if (!queue_->sleepUntil(wall0 + std::chrono::microseconds(si.frame.utime - utime0))) {
          break;
        }
      }
      it.frame = std::move(si.frame);
      it.captured = Clock::now();
      it.host_utime =
          std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
    }
    queue_->push(std::move(it), drop);
  }
  Queue::Item end;
  end.kind = Queue::Kind::kEnd;
  queue_->pushSentinel(std::move(end));
}

void Runtime::applyPending() {
  std::shared_ptr<const VoParams> p;
  {
    std::lock_guard<std::mutex> lk(pending_mu_);
    p = std::move(pending_);
    pending_.reset();
  }
  if (!p) return;
  try {
    odometry_->setParams(*p);
    ++counters_.params_applied;
  } catch (const std::exception& e) {
    ++counters_.params_rejected;
    const std::string msg = std::string("pending parameters rejected: ") + e.what();
    for (auto& sink : sinks_) sink->onWarning(msg);
  }
}

void Runtime::drainEvents() {
  std::vector<TuningEvent> ev;
  {
    std::lock_guard<std::mutex> lk(pending_mu_);
    ev.swap(events_);
  }
  for (const TuningEvent& e : ev) {
    for (auto& sink : sinks_) sink->onTuningEvent(e);
    for (auto& sink : event_sinks_) sink->onTuningEvent(e);
  }
}

void Runtime::startKeyframeDetection() {
  if (keyframe_detection_.valid()) return;
  // Self-contained (copies, pixels shared and never written): the odometry may change meanwhile.
  Odometry::KeyframeJob job = odometry_->keyframeJob();
  if (!job) return;
  keyframe_detection_ = std::async(std::launch::async, std::move(job));
}

double Runtime::collectKeyframeDetection(uint64_t next_seq) {
  if (!keyframe_detection_.valid()) return -1;
  const bool due = odometry_->pendingKeyframeDue() <= next_seq;
  const bool ready = keyframe_detection_.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
  if (!due && !ready) return -1;
  const auto t0 = Clock::now();
  try {
    odometry_->provideKeyframe(keyframe_detection_.get());
  } catch (const std::exception&) {
    // The odometry detects the keyframe itself (and reports what is wrong with it).
  }
  return msSince(t0);
}

void Runtime::voLoop(RunSummary& s) {
  std::mt19937_64 reservoir_rng(0x5eed);
  uint64_t timed = 0;
  for (;;) {
    applyPending();
    drainEvents();
    if (stop_.load()) {
      s.stopped = true;
      break;
    }
    std::optional<Queue::Item> it = queue_->pop();
    if (!it) continue;
    if (it->kind == Queue::Kind::kEnd) break;
    if (it->kind == Queue::Kind::kFailed) {
      s.failed = true;
      s.failure = it->error;
      break;
    }
    counters_.captured = captured_.load();
    counters_.dropped = queue_->dropped.load();
    if (it->kind == Queue::Kind::kBad) {
      ++counters_.skipped;
      const std::string msg = "skipped bad frame: " + it->error;
      for (auto& sink : sinks_) sink->onWarning(msg);
      continue;
    }
    const auto t0 = Clock::now();
    VoThreadTiming vt;
    FrameResult r;
    try {
      vt.kf_wait_ms = collectKeyframeDetection(it->frame.seq);
      r = odometry_->process(it->frame);
      r.host_utime = it->host_utime;
      startKeyframeDetection();
    } catch (const std::exception& e) {
      s.failed = true;
      s.failure = "frame " + std::to_string(it->frame.seq) + " (" + it->frame.source_name + "): odometry: " + e.what();
      break;
    }
    vt.process_ms = msSince(t0);
    const auto t1 = Clock::now();
    for (auto& hook : hooks_) hook(r, odometry_->reference(), it->frame);
    vt.hooks_ms = msSince(t1);
    ++counters_.processed;
    ++s.by_status[r.status];
    const auto t2 = Clock::now();
    for (auto& sink : sinks_) sink->onFrame(r, counters_);
    vt.sinks_ms = msSince(t2);
    vt.total_ms = msSince(t0);
    vt.latency_ms = msSince(it->captured);
    ++timed;
    if (s.stage_times.size() < kMaxTimingSamples) {
      s.stage_times.push_back(r.times);
      s.vo_timing.push_back(vt);
    } else {
      const uint64_t j = std::uniform_int_distribution<uint64_t>(0, timed - 1)(reservoir_rng);
      if (j < kMaxTimingSamples) {
        s.stage_times[j] = r.times;
        s.vo_timing[j] = vt;
      }
    }
  }
  if (stop_.load()) s.stopped = true;
  counters_.discarded_at_stop += queue_->clear();
  counters_.captured = captured_.load();
  counters_.dropped = queue_->dropped.load();
  for (auto& hook : stop_hooks_) hook();
  // Last chance for events posted while we were finishing (e.g. a tuner's ABORTED on shutdown).
  drainEvents();
}

void Runtime::warmUp() const {
  // The process's first AKAZE call pays for OpenCV's thread pool and first-touch memory (48 ms
  // against 25-30 ms for the next frames on the 2-core bench machine). Paid on a textured
  // dummy frame before capture starts, it stays out of the first pose's latency. A local RNG:
  // nothing the odometry draws from changes.
  if (camera_.width <= 0 || camera_.height <= 0) return;
  Frame f;
  f.rgb = cv::Mat(camera_.height, camera_.width, CV_8UC3);
  cv::RNG rng(0x5eed);
  rng.fill(f.rgb, cv::RNG::UNIFORM, 0, 256);
  f.depth = cv::Mat(camera_.height, camera_.width, CV_16UC1, cv::Scalar(std::min(65535.0, 1.5 * camera_.depth_scale)));
  try {
    (void)extractFeatures(f, camera_, odometry_->detectionParams());
  } catch (const std::exception&) {
    // Only a warm-up: the first real frame reports whatever is wrong.
  }
}

RunSummary Runtime::run() {
  if (ran_) throw std::logic_error("Runtime::run called twice");
  ran_ = true;
  RunSummary s;
  const auto t0 = Clock::now();
  for (auto& sink : sinks_) sink->onStart(source_->describe(), camera_);
  // The VO thread warms the detector up before the capture thread starts delivering frames.
  std::promise<void> warm;
  std::future<void> warmed = warm.get_future();
  std::string sink_error;
  std::thread vo([&] {
    warmUp();
    warm.set_value();
    try {
      voLoop(s);
    } catch (const std::exception& e) {
      // A sink or hook threw (disk full, ...): stop cleanly and report it.
      sink_error = e.what();
    }
    // Unblock the capture thread whatever happened (it may wait for room in the queue).
    stop_.store(true);
    queue_->stop();
  });
  warmed.wait();
  std::thread capture([this] { captureLoop(); });
  vo.join();
  capture.join();
  if (!sink_error.empty() && !s.failed) {
    s.failed = true;
    s.failure = sink_error;
  }
  for (auto& sink : sinks_) {
    try {
      sink->flush();
    } catch (const std::exception& e) {
      if (!s.failed) {
        s.failed = true;
        s.failure = e.what();
      }
    }
  }
  s.counters = counters_;
  s.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return s;
}

// ------------------------------------------------------------------------------ SignalStopper

// A handler that only writes the signal number to a pipe (async-signal-safe), read by a normal
// thread. A handler, unlike a blocked mask, covers threads that libraries started before us.
namespace {
std::atomic<int> g_signal_pipe_wr{-1};
// A signal that came while no SignalStopper existed (captureStopSignalsEarly).
std::atomic<int> g_early_signal{0};
extern "C" void onStopSignal(int signo) {
  const int fd = g_signal_pipe_wr.load();
  if (fd >= 0) {
    const unsigned char b = static_cast<unsigned char>(signo);
    [[maybe_unused]] const ssize_t n = ::write(fd, &b, 1);
  } else {
    int none = 0;
    g_early_signal.compare_exchange_strong(none, signo);
  }
}
constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP};
}  // namespace

void captureStopSignalsEarly() {
  struct sigaction sa {};
  sa.sa_handler = onStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  for (int s : kStopSignals) sigaction(s, &sa, nullptr);
}

struct SignalStopper::Impl {
  int fds[2] = {-1, -1};
  struct sigaction old[3] {};
  std::thread thread;
};

SignalStopper::SignalStopper(std::function<void(int)> on_signal) : impl_(std::make_unique<Impl>()) {
  if (::pipe(impl_->fds) != 0) throw std::runtime_error("SignalStopper: pipe() failed");
  int expected = -1;
  if (!g_signal_pipe_wr.compare_exchange_strong(expected, impl_->fds[1])) {
    ::close(impl_->fds[0]);
    ::close(impl_->fds[1]);
    throw std::logic_error("SignalStopper: only one may exist at a time");
  }
  struct sigaction sa {};
  sa.sa_handler = onStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  for (int i = 0; i < 3; ++i) sigaction(kStopSignals[i], &sa, &impl_->old[i]);
  impl_->thread = std::thread([this, cb = std::move(on_signal)] {
    for (;;) {
      unsigned char b = 0;
      const ssize_t n = ::read(impl_->fds[0], &b, 1);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0 || b == 0) return;  // 0: the destructor's wake-up byte
      received_.store(b);
      if (cb) cb(b);
    }
  });
  // A signal from before this stopper existed (captureStopSignalsEarly) is delivered now.
  if (const int early = g_early_signal.exchange(0); early != 0) {
    const unsigned char b = static_cast<unsigned char>(early);
    [[maybe_unused]] const ssize_t n = ::write(impl_->fds[1], &b, 1);
  }
}

SignalStopper::~SignalStopper() {
  for (int i = 0; i < 3; ++i) sigaction(kStopSignals[i], &impl_->old[i], nullptr);
  const unsigned char zero = 0;
  [[maybe_unused]] const ssize_t n = ::write(impl_->fds[1], &zero, 1);
  impl_->thread.join();
  g_signal_pipe_wr.store(-1);
  ::close(impl_->fds[0]);
  ::close(impl_->fds[1]);
}

}  // namespace rgbdvo
