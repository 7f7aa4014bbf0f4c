#include "tools/app/run_eval.hpp"

#include <filesystem>
#include <iomanip>

#if __has_include("core/metrics.hpp")
#include "core/metrics.hpp"
#define RGBDVO_HAVE_METRICS 1
#endif

namespace rgbdvo {

GroundTruth sourceGroundTruth(const std::string& spec, const FrameSource&) {
  GroundTruth gt;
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
  os << "accuracy:   (metrics call to be wired)\n";
#else
  os << "accuracy:   not computed: this build has no core/metrics.hpp yet (" << est.size() << " poses, "
     << gt.traj.size() << " ground-truth poses from " << gt.origin << ")\n";
#endif
}

}  // namespace rgbdvo
