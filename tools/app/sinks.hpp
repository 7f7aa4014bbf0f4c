/// The runtime's standard sinks: trajectory file, stats CSV, LCM, terminal progress, warnings,
/// and an in-memory trajectory for the end-of-run ATE/RPE.
#pragma once

#include "rgbdvo/core/trajectory.hpp"
#include "rgbdvo/tools/app/runtime.hpp"

#include <chrono>
#include <cstdio>
#include <memory>
#include <ostream>
#include <string>

namespace rgbdvo {

/// TUM trajectory (timestamp tx ty tz qx qy qz qw, camera to world), one line per processed
/// frame, flushed per line. Frames with status kBadFrame (not processed) are not written.
/// A failed write throws (the runtime then stops the run; see TumTrajectoryWriter).
class TrajectorySink : public Sink {
 public:
  /// `write_to`: the file actually written (a temporary name; see CheckedLineWriter).
  explicit TrajectorySink(const std::string& path, const std::string& write_to = "");  ///< throws std::runtime_error naming the path
  void onFrame(const FrameResult& r, const RunCounters& c) override;
  void flush() override;
  /// Poses that are in the file (whole lines, flushed).
  uint64_t posesWritten() const { return writer_.posesWritten(); }
  /// Flushes and closes the file (fclose checked); throws like flush().
  void close() { writer_.close(); }
  const std::string& path() const { return writer_.path(); }

 private:
  TumTrajectoryWriter writer_;
};

/// One CSV row per processed frame with every FrameResult field, the per-stage times, the
/// VO-thread running counters and params_version; flushed per line. Tuning events and warnings
/// go to the same file as comment lines ("# tuning ..." / "# warning ..."). Every write is checked
/// (CheckedLineWriter): a failed one throws naming the file and errno.
class StatsCsvSink : public Sink {
 public:
  explicit StatsCsvSink(const std::string& path, const std::string& write_to = "");  ///< throws std::runtime_error naming the path
  void onFrame(const FrameResult& r, const RunCounters& c) override;
  void onTuningEvent(const TuningEvent& e) override;
  void onWarning(const std::string& message) override;
  void flush() override;
  /// The header row (no newline).
  static std::string header();
  /// Frame rows in the file.
  uint64_t rowsWritten() const { return rows_; }

 private:
  CheckedLineWriter out_;
  uint64_t rows_ = 0;
};

/// Prints warnings (bad frames, rejected parameters) and tuning events (info), one timestamped
/// line each (tools/app/log.hpp: level filter, copy in the --log-file), to a stream (stderr by
/// default). After `max_lines` warnings it only counts them.
class LogSink : public Sink {
 public:
  explicit LogSink(std::ostream& os, int max_lines = 20) : os_(os), max_lines_(max_lines) {}
  void onFrame(const FrameResult&, const RunCounters&) override {}
  void onTuningEvent(const TuningEvent& e) override;
  void onWarning(const std::string& message) override;
  void flush() override;

 private:
  void emit(int level, const std::string& message);
  std::ostream& os_;
  int max_lines_;
  int warnings_ = 0;
};

/// Progress: frames done of `total` (when the source knows it, >= 0) with an ETA for replays.
/// On a terminal one line updated in place ("\r", at most 5 times a second); otherwise
/// (`rgbdvo run --progress` into a file or pipe) a plain line every 2 seconds.
class ProgressSink : public Sink {
 public:
  explicit ProgressSink(std::ostream& os, int64_t total = -1, bool terminal = true)
      : os_(os), total_(total), terminal_(terminal) {}
  /// The progress text after `done` frames in `elapsed_s` seconds: "frame 12/144 (8 %) ...
  /// ETA 0:29" (no total, no ETA when total < 0).
  static std::string text(uint64_t done, int64_t total, double elapsed_s);
  void onStart(const std::string& source, const CameraIntrinsics& camera) override;
  void onFrame(const FrameResult& r, const RunCounters& c) override;
  void flush() override;

 private:
  std::ostream& os_;
  std::chrono::steady_clock::time_point t0_, last_;
  int64_t total_;
  bool terminal_;
  uint64_t n_ok_ = 0, n_failed_ = 0;
  bool printed_ = false;
};

/// Keeps every processed frame's pose in memory (for ATE/RPE at the end of a run).
class TrajectoryCollector : public Sink {
 public:
  void onFrame(const FrameResult& r, const RunCounters& c) override;
  const Trajectory& trajectory() const { return traj_; }

 private:
  Trajectory traj_;
};

#ifdef RGBDVO_HAVE_LCM
class LcmPublisher;
/// Hands each result to an LcmPublisher (pose_t + odometry_t) and each tuning event
/// (tuning_event_t); the publisher's own thread does the sending. flush() waits up to
/// `flush_timeout_s` for the queue to drain. A failed write of a file:// log throws (from the
/// next onFrame or from flush), which ends the run with that error.
class LcmSink : public Sink {
 public:
  explicit LcmSink(std::shared_ptr<LcmPublisher> publisher, double flush_timeout_s = 2.0);
  void onFrame(const FrameResult& r, const RunCounters& c) override;
  void onTuningEvent(const TuningEvent& e) override;
  void flush() override;
  const std::shared_ptr<LcmPublisher>& publisher() const { return pub_; }

 private:
  std::shared_ptr<LcmPublisher> pub_;
  double flush_timeout_s_;
};
#endif

}  // namespace rgbdvo
