#include "tools/app/run_eval.hpp"

#include <filesystem>
#include <iomanip>

#include "core/metrics.hpp"
#include "drivers/synth_source.hpp"

namespace rgbdvo {

GroundTruth sourceGroundTruth(const std::string& spec, const FrameSource&, int frames, uint64_t seed) {
  GroundTruth gt;
  if (spec.rfind("synth:", 0) == 0) {
    gt.traj = synthGroundTruth(spec.substr(6), frames, seed);
    gt.origin = spec + " (by construction)";
    return gt;
  }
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
  try {
    const AteResult ate = computeAte(gt.traj, est);
    os << std::fixed << std::setprecision(4) << "accuracy:   ATE rmse " << ate.rmse_m << " m (max " << ate.max_m
       << " m) over " << ate.matched << " poses";
    try {
      const RpeResult rpe = computeRpeFrames(gt.traj, est, kRpeDeltaFrames);
      os << "; RPE over " << kRpeDeltaFrames << (kRpeDeltaFrames == 1 ? " frame: " : " frames: ") << rpe.trans_rmse_m << " m, " << std::setprecision(3) << rpe.rot_rmse_deg << " deg over "
         << rpe.pairs << " pairs";
    } catch (const std::exception& e) {
      os << "; RPE over " << kRpeDeltaFrames << (kRpeDeltaFrames == 1 ? " frame" : " frames") << ": none (" << e.what() << ")";
    }
    os << " (vs " << gt.origin << ")\n";
    os.unsetf(std::ios::floatfield);
  } catch (const std::exception& e) {
    os << "accuracy:   none: " << e.what() << "\n";
  }
}

}  // namespace rgbdvo
