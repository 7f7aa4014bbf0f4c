/// The LCM side of rgbdvo: opening a bus with a clear diagnosis, a publisher that never blocks
/// the VO thread for long, and a listener that counts what arrives.
///
/// LCM appears only here (lcm/) and in the generated types (build/lcm_gen/cpp/rgbdvo/*.hpp).
/// Channels default to RGBDVO_POSE (rgbdvo.pose_t), RGBDVO_ODOMETRY (rgbdvo.odometry_t) and
/// RGBDVO_TUNING (rgbdvo.tuning_event_t).
///
/// URLs: memq:// (in-process only), udpm://ADDR:PORT?ttl=N (needs a multicast route),
/// file://PATH?mode=w (record a log) or file://PATH?mode=r[&speed=0] (replay one),
/// tcpq://HOST:PORT (an lcm tcpq server). An empty URL is rejected: LCM would silently fall back
/// to its default udpm group on the real network.
#pragma once

#include "rgbdvo/core/odometry.hpp"
#include "rgbdvo/core/body_frame.hpp"
#include "rgbdvo/core/tuning_event.hpp"

#include <array>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace lcm {
class LCM;
}


namespace rgbdvo {

/// Channel names (UPPER_SNAKE).
struct LcmChannels {
  std::string pose = "RGBDVO_POSE";
  std::string odometry = "RGBDVO_ODOMETRY";
  std::string tuning = "RGBDVO_TUNING";
  std::string info = "RGBDVO_INFO";
};

/// An LCM URL that cannot be opened; the message names the URL and what is missing.
struct LcmError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// One LCM instance, shared by a publisher and (for memq://) in-process listeners.
/// LCM's own functions are internally synchronised: publish and handle may run on different
/// threads.
class LcmBus {
 public:
  /// Opens `url`. Throws LcmError with a one-line diagnosis when LCM is not good(), e.g.
  /// "LCM udpm://239.255.76.67:7667?ttl=0: no multicast route; udpm needs one: ip route add
  /// 224.0.0.0/4 dev lo (inside a private namespace), or use memq:// or file://PATH?mode=w".
  /// LCM's own stderr chatter during the attempt is captured and folded into the message.
  static std::shared_ptr<LcmBus> open(const std::string& url);
  ~LcmBus();
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  const std::string& url() const { return url_; }
  /// "memq", "udpm", "file", "tcpq".
  const std::string& provider() const { return provider_; }
  /// True for file://...?mode=r (replay of a log; handle() returns < 0 at its end).
  bool isLogReader() const { return log_reader_; }
  /// True for file://PATH?mode=w: rgbdvo writes that log itself (LCM's own log provider buffers
  /// its writes and ignores write errors, so a full disk would go unnoticed), every event
  /// checked and flushed. There is then no lcm::LCM instance: lcm() throws std::logic_error.
  bool isLogWriter() const { return log_writer_; }
  /// The underlying instance (include <lcm/lcm-cpp.hpp> to use it).
  lcm::LCM& lcm();

  /// Dispatches for at most `timeout_ms` (lcm handleTimeout) while holding the bus's dispatch
  /// lock. liblcm 1.3.1 frees or compacts a subscription list that lcm_dispatch_handlers is still
  /// walking when a subscription is removed (or added) from another thread during a dispatch
  /// (fixed upstream after 1.3.1; see lcm/README.md): LcmListener
  /// subscribes and unsubscribes under the same lock, so no dispatch is ever in flight then.
  int handle(int timeout_ms);
  /// The lock handle() holds; hold it to subscribe or unsubscribe on a bus that another thread
  /// may be dispatching.
  std::recursive_mutex& dispatchMutex() { return dispatch_mu_; }

  /// Log writer only: appends one event (timestamp now) and flushes it. Returns "" on success,
  /// else "LCM log 'PATH': write failed: <errno text>"; after a failure the torn event is cut off
  /// and every later call fails with the same message.
  std::string writeLogEvent(const std::string& channel, const void* data, size_t size);
  /// Log writer only: flushes and closes the file (fclose checked); "" or the error. Idempotent.
  std::string closeLog();

 private:
  LcmBus() = default;
  std::unique_ptr<lcm::LCM> lcm_;
  std::string url_, provider_;
  bool log_reader_ = false;
  std::recursive_mutex dispatch_mu_;
  bool log_writer_ = false;
  std::FILE* log_file_ = nullptr;
  std::string log_path_, log_error_;
  int64_t log_bytes_ = 0;   ///< bytes of whole events on disk
  int64_t log_events_ = 0;
};

/// Counters of a publisher.
struct PublisherStats {
  uint64_t queued = 0;          ///< messages accepted into the queue (a frame is 2: pose + odometry)
  uint64_t published = 0;       ///< messages handed to LCM successfully
  uint64_t dropped_full = 0;    ///< messages refused because the queue was full
  uint64_t publish_errors = 0;  ///< lcm publish returned an error
};

/// Publishes frame results and tuning events from a dedicated thread. The caller's cost is
/// filling two fixed-size structs and a mutex-guarded push; when the queue is full the message
/// is dropped and counted (the VO thread never waits for the network).
///
/// The caller does not wake the sending thread for each message: on a loaded machine the woken
/// thread preempts the caller (measured: 13 ms at p99 on the VO thread). The sender wakes itself
/// every `poll_ms` (a condition-variable timed wait), and is woken early only when the queue is
/// half full, on flush() and on destruction. Messages thus leave at most `poll_ms` late.
class LcmPublisher {
 public:
  /// `capacity`: messages buffered (>= 2); `poll_ms` in (0, 1000]. Throws std::invalid_argument
  /// for a null bus, empty channel names or a bad poll_ms.
  LcmPublisher(std::shared_ptr<LcmBus> bus, LcmChannels channels, size_t capacity = 256, double poll_ms = 2.0);
  ~LcmPublisher();  ///< flushes (up to 2 s) and joins the thread
  LcmPublisher(const LcmPublisher&) = delete;
  LcmPublisher& operator=(const LcmPublisher&) = delete;

  /// The camera-to-body extrinsic applied to every published pose (core/body_frame.hpp); default
  /// opticalToBody(). pose_t then carries T_local_body (x forward, z up), its vel in the local
  /// frame and its rotation_rate in the body frame (bot_core's conventions); odometry_t's
  /// T_ref_cur becomes the body's relative motion. Call before the first publishFrame.
  void setBodyFrame(const Eigen::Isometry3d& T_body_camera);
  /// true: pose_t.utime and odometry_t.utime are the host's wall clock at the frame's receipt
  /// (FrameResult::host_utime, set by the runtime; a result without it keeps its utime), so they
  /// match other host-stamped sensors; false (default): the source's capture time.
  void setHostUtime(bool host);
  const Eigen::Isometry3d& bodyFrame() const;

  /// Queues the frame's pose_t and odometry_t. `dropped_frames` / `skipped_frames` are the
  /// runtime's running totals. Returns false when the queue was full (both dropped, counted).
  bool publishFrame(const FrameResult& r, uint64_t dropped_frames, uint64_t skipped_frames);
  /// Queues a tuning_event_t. Returns false when the queue was full.
  bool publishTuning(const TuningEvent& e);
  /// Queues an info_t (rgbdvo's version, `source`, `params` text, the body frame): call once
  /// before the first frame, so that it heads an LCM log. Returns false when the queue was full.
  bool publishInfo(const std::string& source, const std::string& params);
  /// Waits until everything queued has been handed to LCM, at most `timeout_s`. True if drained.
  bool flush(double timeout_s = 2.0);
  PublisherStats stats() const;
  /// Called on the sending thread when publishing starts failing (the first error, with errno's
  /// text and the channel) and when it recovers (a message goes out again): one line each, for
  /// the log. Set before the first publish.
  void onStateChange(std::function<void(const std::string&)> cb);
  /// The first write error of a file://...?mode=w log ("" = none): the run must then fail.
  std::string writeError() const;
  const LcmChannels& channels() const;
  const std::shared_ptr<LcmBus>& bus() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// What a listener has seen so far.
struct ListenerStats {
  uint64_t n_pose = 0, n_odometry = 0, n_tuning = 0;
  uint64_t decode_errors = 0;      ///< messages on our channels refused as malformed (lcm/wire_check.hpp), never decoded
  std::string last_decode_error;   ///< why the latest one was refused: type, field, byte offset
  // odometry sequence numbers
  bool have_seq = false;
  int64_t first_seq = 0, last_seq = 0;
  uint64_t gaps = 0;               ///< times seq jumped by more than 1
  uint64_t missing = 0;            ///< sum over jumps of the frames not seen
  uint64_t out_of_order = 0;       ///< seq not above the previous one
  // latest pose
  bool have_pose = false;
  int64_t pose_utime = 0;
  std::array<double, 3> pos{};
  std::array<double, 4> orientation{{1, 0, 0, 0}};  ///< w, x, y, z
  // latest odometry
  int64_t odo_utime = 0;
  int status = 0;
  int n_loop2 = 0;
  int64_t dropped_frames = 0, skipped_frames = 0;
  int params_version = 0;
  double t_total_ms = 0;
  bool covariance_valid = false;   ///< the latest odometry_t carried a covariance
  double sigma_t_m = 0;            ///< its RMS translation sigma, sqrt(mean of the 3 variances), metres
  // latest tuning event
  bool have_tuning = false;
  int tuning_kind = 0;
  int64_t tuning_job = 0;
  int tuning_evaluations = 0;
  double tuning_fitness_after = 0;
  std::string tuning_message;
};

/// Subscribes to the three channels of a bus and keeps ListenerStats (and, on request, every
/// odometry seq and pose/odometry utime, for tests).
class LcmListener {
 public:
  LcmListener(std::shared_ptr<LcmBus> bus, LcmChannels channels, bool keep_history = false);
  ~LcmListener();
  LcmListener(const LcmListener&) = delete;
  LcmListener& operator=(const LcmListener&) = delete;

  /// Dispatches messages for at most `timeout_ms`. Returns > 0 when one was handled, 0 on
  /// timeout, < 0 on error or at the end of a replayed log.
  int handle(int timeout_ms);
  ListenerStats stats() const;
  std::vector<int64_t> odometrySeqs() const;
  std::vector<int64_t> odometryUtimes() const;
  std::vector<int64_t> poseUtimes() const;
  /// Name of an odometry_t status code ("SUCCESS", "RANSAC_FAILED", ...).
  static const char* statusName(int status);
  static const char* tuningKindName(int kind);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbdvo
