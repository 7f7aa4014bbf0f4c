/// What the on-line tuner reports while it works: one event per job start, new best, end or abort.
///
/// A plain value (no LCM): the runtime hands events to its sinks (LCM publishes them as
/// rgbdvo.tuning_event_t, the stats and log sinks print them).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace rgbdvo {

struct TuningEvent {
  enum class Kind {
    kStarted = 0,  ///< a job was launched on a window of recent frames
    kNewBest = 1,  ///< a job found a better candidate (theta_new, fitness_after)
    kFinished = 2, ///< a job ended; theta_new is what it applied (theta_old when nothing beat it)
    kAborted = 3,  ///< a job was abandoned; `message` says why; nothing applied
  };
  Kind kind = Kind::kStarted;
  int64_t utime = 0;             ///< capture time of the latest processed frame, microseconds
  int64_t job_id = 0;            ///< increasing from 1; all events of a job share it
  uint64_t trigger_seq = 0;      ///< frame whose result triggered the job
  uint64_t window_first_seq = 0; ///< first frame of the evaluation window
  uint64_t window_last_seq = 0;  ///< last frame of the evaluation window
  int evaluations = 0;           ///< candidates evaluated so far
  double duration_ms = 0;        ///< wall time since the job started, milliseconds
  /// theta in the paper's order: d_e1_m, gamma_o1, d_e2_m, gamma_o2, tau_a (thetaNames()).
  std::array<double, 5> theta_old{};
  std::array<double, 5> theta_new{};
  /// Further knobs the job searched, by paramTable() name, with old and new values.
  std::vector<std::string> extra_names;
  std::vector<double> extra_old, extra_new;
  double fitness_before = std::numeric_limits<double>::infinity();  ///< lower is better
  double fitness_after = std::numeric_limits<double>::infinity();
  int params_version = 0;        ///< version in force after this event
  std::string message;
};


inline const char* toString(TuningEvent::Kind k) {
  switch (k) {
    case TuningEvent::Kind::kStarted: return "STARTED";
    case TuningEvent::Kind::kNewBest: return "NEW_BEST";
    case TuningEvent::Kind::kFinished: return "FINISHED";
    case TuningEvent::Kind::kAborted: return "ABORTED";
  }
  return "UNKNOWN";
}

}  // namespace rgbdvo
