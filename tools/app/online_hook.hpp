/// Wires the on-line tuner (tuner/online_tuner.hpp) into the runtime loop, and records which
/// parameter set each params_version stands for.
#pragma once

#include "rgbdvo/config/config.hpp"
#include "rgbdvo/core/text.hpp"
#include "rgbdvo/tools/app/runtime.hpp"
#include "rgbdvo/tuner/online_tuner.hpp"

#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <ostream>
#include <set>
#include <string>

namespace rgbdvo {

/// Creates the tuner and plugs it in: a frame hook feeds it every processed frame (with
/// Odometry::lastDetection() and the parameters in force), new parameters go through
/// Runtime::setPendingParams (swapped between frames), events through Runtime::postTuningEvent,
/// and a stop hook shuts it down when the VO loop ends. `offline_best` is particle 0 of every job:
/// the parameters the run started with, before withDetectionFloor(). The runtime must have been
/// built with withDetectionFloor(offline_best, options) and must outlive the returned tuner's
/// use (the tuner holds a reference to it; it is shut down at the end of run()).
std::shared_ptr<OnlineTuner> attachOnlineTuner(Runtime& rt, const VoParams& offline_best, const OnlineTunerOptions& options);

/// The tuner options of a run configuration's `online_tuner:` section (config/rgbdvo.yaml).
/// `ground_truth` feeds fitness `rpe`. Throws std::invalid_argument for a bad knob or fitness name.
OnlineTunerOptions onlineOptions(const RunConfig& cfg, const Trajectory& ground_truth = {});

/// End-of-run lines: trigger and job counts, trigger-to-applied times, one line per job.
void printOnlineSummary(std::ostream& os, const OnlineTuner& tuner);

/// Writes one CSV row per parameter version the first time a frame uses it:
/// "params_version,first_seq,first_utime,<every paramTable() name>", so the stats file's
/// params_version column maps to a full parameter set. `lookup` gives the set of a version
/// (OnlineTuner::paramsForVersion); a version it does not know is written with the values
/// left empty.
class ParamsVersionSink : public Sink {
 public:
  ParamsVersionSink(const std::string& path, std::function<std::optional<VoParams>(int)> lookup,
                    const std::string& write_to = "");  ///< throws naming the path
  void onFrame(const FrameResult& r, const RunCounters& c) override;
  void flush() override;

 private:
  CheckedLineWriter out_;
  std::function<std::optional<VoParams>(int)> lookup_;
  std::set<int> written_;
};

}  // namespace rgbdvo
