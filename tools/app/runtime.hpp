/// The real-time loop: a capture thread, a bounded frame queue, a VO thread, and sinks.
///
///   FrameSource --capture thread--> FrameQueue (bounded) --VO thread--> Odometry::process
///                                                                      --> hooks, sinks
///
/// Threads and states. `run()` starts the capture thread and runs the VO loop on a second
/// thread, then joins both and flushes every sink; it returns a RunSummary. The states are
/// running -> stopping (requestStop(), kFailed, frame limit, or end of stream) -> done.
///  - Capture thread: pulls SourceItems; paces replay at the recorded utime rate when
///    `realtime`; pushes frames and bad-frame notices into the queue. When the queue is full
///    the policy decides: kDropOldest evicts the oldest queued frame and counts it (what a live
///    camera does when the VO falls behind); kBlock waits for room (replay as fast as possible
///    processes every frame). kAuto = kDropOldest for live sources and `realtime`, else kBlock.
///    At kEnd / kFailed / stop it pushes an end-of-stream sentinel, which is never dropped.
///  - VO thread: pops items in order. A frame goes through Odometry::process, then the frame
///    hooks (the on-line tuner plugs in here), then every sink's onFrame. A bad frame is counted,
///    reported once through onWarning and skipped. Between frames it applies pending parameters
///    (setPendingParams) with Odometry::setParams and delivers queued tuning events to sinks.
///  - Stop (requestStop, e.g. from SIGINT/SIGTERM): the capture thread stops pulling; the VO
///    thread finishes the frame in hand, discards what is still queued (counted), and every sink
///    is flushed. kFailed from the source stops the same way and sets RunSummary::failed.
///
/// All sink calls happen on the VO thread (or on the caller's thread after it ended), so sinks
/// need no locking. requestStop, setPendingParams and postTuningEvent are thread-safe.
#pragma once

#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/core/odometry.hpp"
#include "rgbdvo/core/params.hpp"
#include "rgbdvo/drivers/frame_source.hpp"
#include "rgbdvo/core/tuning_event.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace rgbdvo {

/// Running totals handed to sinks with every frame.
struct RunCounters {
  uint64_t captured = 0;           ///< items pulled from the source (frames + bad frames)
  uint64_t processed = 0;          ///< frames that went through Odometry::process
  uint64_t dropped = 0;            ///< frames evicted from the full queue (VO fell behind)
  uint64_t skipped = 0;            ///< bad frames from the source, skipped with a warning
  uint64_t discarded_at_stop = 0;  ///< frames still queued when a stop was requested
  uint64_t params_applied = 0;     ///< pending parameter sets applied between frames
  uint64_t params_rejected = 0;    ///< pending parameter sets that failed validation
};

/// Receives every result; all calls come from one thread at a time (see the header comment).
class Sink {
 public:
  virtual ~Sink() = default;
  /// Called once before the first frame with the source's description and camera.
  virtual void onStart(const std::string& /*source*/, const CameraIntrinsics& /*camera*/) {}
  virtual void onFrame(const FrameResult& r, const RunCounters& c) = 0;
  /// A tuning event (from the on-line tuner, via Runtime::postTuningEvent).
  virtual void onTuningEvent(const TuningEvent& /*e*/) {}
  /// A counted, non-fatal problem (bad frame, rejected parameters), one line.
  virtual void onWarning(const std::string& /*message*/) {}
  /// Called when the run ends (normally, on stop, or on failure): write out everything.
  virtual void flush() {}
};

/// Generic receiver of tuning events, for code that only cares about those.
class TuningEventSink {
 public:
  virtual ~TuningEventSink() = default;
  virtual void onTuningEvent(const TuningEvent& e) = 0;
};

/// Called on the VO thread after each processed frame, before the sinks. `features` is
/// odometry.reference(): the frame's own features when it became the reference (its seq equals
/// r.seq), else the last good frame's (or nullptr before any). The frame itself is passed so a
/// tuner can keep a window of raw frames. Must not block for long: it delays the next frame.
using FrameHook = std::function<void(const FrameResult& r, const FrameFeatures* features, const Frame& frame)>;

enum class OverflowPolicy { kAuto, kDropOldest, kBlock };

struct RuntimeOptions {
  size_t queue_capacity = 4;       ///< frames between capture and VO (>= 1)
  bool realtime = false;           ///< pace replay at the recorded utime rate (live sources never paced)
  OverflowPolicy overflow = OverflowPolicy::kAuto;
  uint64_t max_frames = 0;         ///< stop capture after this many source items (0 = all)
};

/// Per-frame timing on the VO thread, milliseconds.
struct VoThreadTiming {
  double process_ms = 0;  ///< Odometry::process
  double hooks_ms = 0;    ///< frame hooks
  double sinks_ms = 0;    ///< all sinks' onFrame
  double total_ms = 0;    ///< pop-to-done for the frame (excludes waiting for it)
  double latency_ms = 0;  ///< from the source's delivery (paced replay: the frame's due time) to the sinks done: pose published
  double kf_wait_ms = -1; ///< waiting for the second core's keyframe job (detection, anchoring) before this frame (-1: none handed in)
};

/// What a run did.
struct RunSummary {
  RunCounters counters;
  std::map<VoStatus, uint64_t> by_status;  ///< processed frames per status
  bool failed = false;                     ///< the source reported kFailed
  std::string failure;                     ///< its message
  bool stopped = false;                    ///< requestStop() ended the run
  double wall_s = 0;                       ///< run() duration, seconds
  /// Stage times and VO-thread timing per processed frame (at most 20000 kept: beyond that a
  /// uniform reservoir sample, so a long live run stays flat in memory).
  std::vector<StageTimesMs> stage_times;
  std::vector<VoThreadTiming> vo_timing;

  /// Median of each stage over the processed frames (all zero when none).
  StageTimesMs medianStages() const;
};

class Runtime {
 public:
  /// Takes the source and builds the odometry with `camera` and `params`. Throws
  /// std::invalid_argument for a null source, capacity 0 or invalid camera/params.
  Runtime(std::unique_ptr<FrameSource> source, const CameraIntrinsics& camera, const VoParams& params,
          RuntimeOptions options = {});
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  void addSink(std::shared_ptr<Sink> sink);
  void addFrameHook(FrameHook hook);
  void addTuningEventSink(std::shared_ptr<TuningEventSink> sink);
  /// Called on the VO thread once its loop ends (end of stream, stop, source failure), before
  /// the last tuning events are delivered: the on-line tuner stops its job there, so that its
  /// ABORTED event still reaches the sinks.
  void addStopHook(std::function<void()> hook);

  /// Runs to the end of the stream, a failure or a stop. Call once.
  RunSummary run();

  /// Thread-safe and cheap (an atomic store plus a notify); safe to call from any thread,
  /// including a signal-watching thread. Idempotent.
  void requestStop();
  bool stopRequested() const { return stop_.load(); }

  /// Thread-safe: the VO thread applies `p` between frames with Odometry::setParams (the latest
  /// pending set wins; an invalid set is rejected with a warning and counted). Returns true when
  /// it replaced a pending set the VO had not taken yet.
  bool setPendingParams(std::shared_ptr<const VoParams> p);
  /// Thread-safe: queued and delivered to sinks and tuning-event sinks on the VO thread.
  void postTuningEvent(TuningEvent e);

  /// The odometry (for setup before run(): setInitialPose, setMatcher). Not thread-safe during
  /// run(); a hook may read it on the VO thread.
  Odometry& odometry() { return *odometry_; }
  const CameraIntrinsics& camera() const { return camera_; }
  const FrameSource& source() const { return *source_; }

 private:
  struct Queue;
  void captureLoop();
  void voLoop(RunSummary& s);
  void drainEvents();
  void applyPending();
  /// Keyframe detection on a second thread: started when the odometry names a pending keyframe,
  /// handed back before the frame that is due to adopt it.
  /// One AKAZE call on a dummy frame, before the first real one (see runtime.cpp).
  void warmUp() const;
  void startKeyframeDetection();
  /// Hands a finished (or due) keyframe detection to the odometry; returns the ms waited for it,
  /// -1 when none was handed in.
  double collectKeyframeDetection(uint64_t next_seq);

  std::unique_ptr<FrameSource> source_;
  CameraIntrinsics camera_;
  RuntimeOptions opt_;
  std::unique_ptr<Odometry> odometry_;
  std::unique_ptr<Queue> queue_;
  std::vector<std::shared_ptr<Sink>> sinks_;
  std::vector<FrameHook> hooks_;
  std::vector<std::function<void()>> stop_hooks_;
  std::vector<std::shared_ptr<TuningEventSink>> event_sinks_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> captured_{0};
  std::mutex pending_mu_;
  std::shared_ptr<const VoParams> pending_;
  std::vector<TuningEvent> events_;
  RunCounters counters_;  // VO thread
  std::future<std::shared_ptr<const Odometry::PreparedKeyframe>> keyframe_detection_;  // VO thread: the waiting keyframe's job
  bool ran_ = false;
};

/// Installs the stop-signal handler (SIGINT, SIGTERM, SIGHUP) before any SignalStopper exists:
/// a signal that arrives meanwhile is remembered and handed to the first SignalStopper made, so a
/// command that stops on signals does so whenever in its start-up the signal comes. Only for
/// commands that make a SignalStopper (otherwise the signal would be swallowed).
/// Async-signal-safe; callable before main() (from .preinit_array).
void captureStopSignalsEarly();

/// Catches SIGINT, SIGTERM and SIGHUP process-wide (the handler only writes to a pipe) and calls
/// `on_signal(signo)` on a dedicated watcher thread, in normal context, for each one. The
/// destructor restores the previous handlers and joins the watcher. One instance at a time.
class SignalStopper {
 public:
  explicit SignalStopper(std::function<void(int signo)> on_signal);
  ~SignalStopper();
  SignalStopper(const SignalStopper&) = delete;
  SignalStopper& operator=(const SignalStopper&) = delete;
  int signalReceived() const { return received_.load(); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<int> received_{0};
};

}  // namespace rgbdvo
