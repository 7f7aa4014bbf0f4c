/// Synthetic bench: rendered scenes with ground truth by construction.
///
/// Scenarios (see drivers/README_synth.md): "textured", "fast-rotation", "low-texture",
/// "lighting", "robot". The full API (scene, renderer, sensor model, TUM writer) is in
/// drivers/synth_scenario.hpp and drivers/synth_sequence.hpp; these are the entry points the
/// rest of rgbdvo needs.
#pragma once

#include "rgbdvo/core/trajectory.hpp"
#include "rgbdvo/drivers/frame_source.hpp"
#include "rgbdvo/drivers/synth_scenario.hpp"

#include <string>
#include <vector>

namespace rgbdvo {

/// Streams a named scenario ("textured", "fast-rotation", "low-texture", "lighting", ...).
/// Throws SourceError for an unknown name (the message lists the known ones).
std::unique_ptr<FrameSource> makeSynthSource(const std::string& scenario, const SourceOptions& opt);

/// Names of the synthetic scenarios, in a stable order.
std::vector<std::string> synthScenarioNames();

/// Ground truth of a scenario without rendering: T_world_cam of frames 0..frames-1 at their
/// timestamps (frames = 0: the scenario's default). Identical to the source's groundtruth.txt.
/// Throws std::invalid_argument for an unknown name.
Trajectory synthGroundTruth(const std::string& scenario, int frames = 0, uint64_t seed = 0);

/// The scenario's designated hard segment, frames [begin, end) (empty for "textured" and
/// "robot"). For "low-texture" it is where no textured surface is in view (the on-line tuner's
/// trigger). Throws std::invalid_argument for an unknown name.
synth::FrameRange synthHardSegment(const std::string& scenario);

}  // namespace rgbdvo
