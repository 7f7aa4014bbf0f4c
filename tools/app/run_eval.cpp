#include "tools/app/run_eval.hpp"

#include <filesystem>
#include <iomanip>

// The synthetic bench's ground-truth entry point ships with drivers/synth_scenario.hpp.
#if __has_include("drivers/synth_scenario.hpp")
#include "drivers/synth_source.hpp"
#define RGBDVO_HAVE_SYNTH_GT 1
#endif

#if __has_include("core/metrics.hpp")
#include "core/metrics.hpp"
#define RGBDVO_HAVE_METRICS 1
#endif

namespace rgbdvo {

GroundTruth sourceGroundTruth(const std::string& spec, const FrameSource&, int frames, uint64_t seed) {
  GroundTruth gt;
#ifdef RGBDVO_HAVE_SYNTH_GT
  if (spec.rfind("synth:", 0) == 0) {
    gt.traj = synthGroundTruth(spec.substr(6), frames, seed);
    gt.origin = spec + " (by construction)";
    return gt;
  }
#else
  (void)frames;
  (void)seed;
#endif
  if (spec.rfind("tum:", 0) == 0) {
    const std::filesystem::path p = std::filesystem::path(spec.substr(4)) / "groundtruth.txt";
    if (std::filesystem::exists(p)) {
      gt.traj = readTumTrajectory(p.string());
      gt.origin = p.string();
    }
  }
  return gt;
}

void printAccuracy(std::ostream& os, const Trajectory& est, const GroundTruth& gt) {
  if (gt.traj.empty()) {
    os << "accuracy:   no ground truth (give --gt GT.txt)\n";
    return;
  }
#ifdef RGBDVO_HAVE_METRICS
  try {
    const AteResult ate = computeAte(gt.traj, est);
    os << std::fixed << std::setprecision(4) << "accuracy:   ATE rmse " << ate.rmse_m << " m (max " << ate.max_m
       << " m) over " << ate.matched << " poses";
    try {
      const RpeResult rpe = computeRpeSeconds(gt.traj, est, 1.0);
      os << "; RPE over 1 s: " << rpe.trans_rmse_m << " m, " << std::setprecision(3) << rpe.rot_rmse_deg << " deg over "
         << rpe.pairs << " pairs";
    } catch (const std::exception& e) {
      os << "; RPE over 1 s: none (" << e.what() << ")";
    }
    os << " (vs " << gt.origin << ")\n";
    os.unsetf(std::ios::floatfield);
  } catch (const std::exception& e) {
    os << "accuracy:   none: " << e.what() << "\n";
  }
#else
  os << "accuracy:   not computed: this build has no core/metrics.hpp yet (" << est.size() << " poses, "
     << gt.traj.size() << " ground-truth poses from " << gt.origin << ")\n";
#endif
}

}  // namespace rgbdvo
