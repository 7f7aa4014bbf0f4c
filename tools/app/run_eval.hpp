/// Ground truth for a run and the end-of-run accuracy lines (ATE, RPE).
#pragma once

#include "rgbdvo/core/trajectory.hpp"
#include "rgbdvo/drivers/frame_source.hpp"

#include <ostream>
#include <string>

namespace rgbdvo {

/// The RPE delta of `rgbdvo run`'s summary and `rgbdvo eval`'s default: consecutive frames, as
/// evo_rpe's default (--delta 1 --delta_unit f), so both commands print the same figure.
inline constexpr int kRpeDeltaFrames = 1;

struct GroundTruth {
  Trajectory traj;     ///< empty = none known
  std::string origin;  ///< where it came from (file, scenario), for the report
};

/// The source's own ground truth when it has one: tum:DIR -> DIR/groundtruth.txt if present;
/// synth:NAME -> the scenario's poses by construction (`frames`, `seed` as given to the source).
/// Throws std::runtime_error when such a file exists but does not parse.
GroundTruth sourceGroundTruth(const std::string& spec, const FrameSource& source, int frames = 0, uint64_t seed = 0);

/// "accuracy: ATE rmse ... m over N poses; RPE over 1 frame: ... m, ... deg over M pairs (vs ORIGIN)", or
/// a line saying why there is none. Never throws for a poor match: it reports it.
void printAccuracy(std::ostream& os, const Trajectory& est, const GroundTruth& gt);

}  // namespace rgbdvo
