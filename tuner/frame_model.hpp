/// The robot-side frame time of a parameter set, modelled from operation counts.
///
/// A VO run is replayed as the runtime runs it: the tracking core calls Odometry::process() per
/// frame; a keyframe's deferred work (its AKAZE detection and the anchoring to the local map,
/// Odometry::keyframeJob()) runs on the second core. Wall times inside a search are noisy (the
/// machine is shared, candidates run in parallel), so a run is scored by counts instead:
///  - the keypoints the tracking core follows by optical flow (FrameResult::n_detected of each
///    tracked frame: the keyframe's keypoints on an optical-flow frame),
///  - AKAZE detections made on the tracking core (frames whose flow failed),
///  - keyframe jobs (second core),
/// times per-operation costs measured once per tune (FrameCosts, written to OUT/frame_costs.txt
/// and read back by --resume, so that a resumed search scores exactly as the first one):
///   tracking core = (points x point_us / 1000 + inline detections x detect_ms) / frames
///   second core   = jobs x (detect_ms + anchor_ms) / frames
///   frame time    = max(tracking core, second core), the mean over the worst window of
///                   kFrameWindow consecutive frames (a sustained overload of about a second
///                   fills the runtime's queue and drops frames; a short burst does not)
/// The paper's method detects on every frame on one core: frame time = detect_ms + match_ms.
/// A set keeps `--realtime` at the sensor's rate when its frame time is within the budget (the
/// frame interval by default).
#pragma once

#include "rgbdvo/core/params.hpp"

#include <string>

namespace rgbdvo {

struct Sequence;

struct FrameCosts {
  double point_us = 0;   ///< optical flow (pyramid, forward and backward LK) per tracked keypoint
  double detect_ms = 0;  ///< one AKAZE detection with depth lift, at the base set
  double anchor_ms = 0;  ///< a keyframe job beyond its detection (covariances, map anchoring)
  double match_ms = 0;   ///< the paper's method: matching and both RANSAC loops per frame
  bool valid() const { return point_us > 0 && detect_ms > 0; }
};

/// Operation counts of one replay.
struct ReplayCounts {
  int frames = 0;               ///< frames processed (bad frames excluded)
  long long flow_points = 0;    ///< keypoints tracked by optical flow, summed over frames
  int inline_detections = 0;    ///< AKAZE on the tracking core
  int job_detections = 0;       ///< keyframe jobs on the second core
  bool keyframe_method = true;
  bool stopped = false;         ///< the replay stopped early: the budget was exceeded already
  double peak_ms = 0;           ///< frame time over the worst window (set by replayRun with costs)
};

/// Frames of the window the frame time is the worst mean over.
constexpr int kFrameWindow = 30;
/// CPU time of the calling thread, milliseconds (what the costs are measured in).
double threadCpuMs();

struct FrameTime {
  double main_ms = 0, second_ms = 0;
  double frame_ms() const { return main_ms > second_ms ? main_ms : second_ms; }
};
/// The mean over the run. `total_frames`: the frames of the whole run (for a partial run: a
/// lower bound of its mean).
FrameTime modelFrameTime(const ReplayCounts& c, const FrameCosts& k, int total_frames = 0);

enum class BudgetMode { kInfeasible, kPenalty };
const char* toString(BudgetMode m);
/// "infeasible" | "penalty"; throws std::invalid_argument otherwise.
BudgetMode parseBudgetMode(const std::string& s);

struct FrameBudget {
  bool enabled = false;
  double budget_ms = 0;   ///< > 0: this budget; 0: each sequence's frame interval (median)
  BudgetMode mode = BudgetMode::kInfeasible;
  FrameCosts costs;
  /// Penalty mode: fitness x (1 + weight x (frame / budget - 1)) above the budget.
  double penalty_weight = 4.0;
};

/// Measures the costs on `seq` (its images) with the parameter set `p` (the tune's base): a few
/// detections, optical flow between consecutive frames, one replay's keyframe jobs, in thread
/// CPU time, medians (a busy machine inflates wall times, CPU times much less).
FrameCosts measureFrameCosts(const Sequence& seq, const VoParams& p);

std::string formatFrameCosts(const FrameCosts& c);
/// Throws std::invalid_argument naming the file when a value is missing or not a positive number.
FrameCosts parseFrameCosts(const std::string& text, const std::string& where);

}  // namespace rgbdvo
