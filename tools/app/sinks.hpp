/// The runtime's standard sinks: trajectory file, stats CSV, LCM, terminal progress, warnings,
/// and an in-memory trajectory for the end-of-run ATE/RPE.
#pragma once

#include "core/trajectory.hpp"
#include "tools/app/runtime.hpp"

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
  explicit TrajectorySink(const std::string& path);  ///< throws std::runtime_error naming the path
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
  explicit StatsCsvSink(const std::string& path);  ///< throws std::runtime_error naming the path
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

/// Prints warnings (bad frames, rejected parameters) and tuning events, one line each, to a
/// stream (stderr by default). After `max_lines` warnings it only counts them.
class LogSink : public Sink {
 public:
  explicit LogSink(std::ostream& os, int max_lines = 20) : os_(os), max_lines_(max_lines) {}
  void onFrame(const FrameResult&, const RunCounters&) override {}
  void onTuningEvent(const TuningEvent& e) override;
  void onWarning(const std::string& message) override;
  void flush() override;

 private:
  std::ostream& os_;
  int max_lines_;
  int warnings_ = 0;
};

/// A one-line progress display on a terminal ("\r" updates at most 5 times a second).
class ProgressSink : public Sink {
 public:
  explicit ProgressSink(std::ostream& os) : os_(os) {}
  void onStart(const std::string& source, const CameraIntrinsics& camera) override;
  void onFrame(const FrameResult& r, const RunCounters& c) override;
  void flush() override;

 private:
  std::ostream& os_;
  std::chrono::steady_clock::time_point t0_, last_;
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
