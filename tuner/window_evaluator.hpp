/// Scores a candidate parameter set on a window of recent frames: the on-line tuner's fitness.
///
/// A candidate theta runs the odometry's tracking stages over the window from the cache the live
/// VO left (tuner/window.hpp): per frame, selectByResponse(floor detection, tau_A) gives its
/// keypoints, a DistanceTable per (reference, current) pair gives its cross-checked matches
/// exactly, and Odometry::processFeatures runs RANSAC, the final Kabsch and the pose chain with
/// theta's RANSAC settings. Nothing is detected again unless theta changes an AKAZE setting that
/// shapes the scale space (octaves, sublevels, diffusivity): that detection is made once per
/// (frame, setting) at the floor threshold from the raw frame, lazily, and kept for every other
/// candidate of the job.
///
/// Fitness, lower is better. Over the window's frames 0..n-1, tracked frames i = 1..n-1, with
/// s_i = survivors of both RANSAC loops (0 when the frame fails), N* = target_survivors:
///
///  kSelfSupervised (default; needs no ground truth):
///    F = w_s * S + w_r * R + w_c * C + w_k * K, every term in [0, 1]:
///    S = mean_{i in D} max(0, 1 - s_i / N*)                   survivor shortfall (paper: N* = 250)
///        over the demanding frames D: those whose live survivors were below `demanding_below`
///        (the trigger; the paper tuned "to retrieve a satisfying number of keypoints in those
///        demanding frames"), or all tracked frames when none was (or demanding_below = 0)
///    R = mean_{i ok} min(1, rms_i / r0)                        final-Kabsch residual RMS (1 if none ok)
///    C = mean_(a,b) min(1, |t(E_ab)| / t0 + angle(E_ab) / a0), E_ab = (T^direct_ab)^-1 T^chain_ab
///        chained vs direct motion: (a, b) = (0, L), (L, 2L), ... (last b = n-1), L = consistency
///        stride; T^chain_ab = T_w_a^-1 T_w_b from the candidate's pose chain over the window,
///        T^direct_ab from matching frame a directly against frame b (two RANSAC loops, its own
///        DistanceTable); a pair whose direct match fails counts 1
///    K = min(1, mean_i n_with_depth_i / K0)                   keypoint cost (matching is O(n^2))
///    defaults: w_s = 1, w_r = 0.25, r0 = 0.01 m, w_c = 0.5, t0 = 0.01 m, a0 = 0.5 deg, L = 3,
///    w_k = 0.05, K0 = 3000.
///  kRpe (replay with ground truth; the paper's on-line fitness):
///    F = translational RPE RMSE over consecutive window frames, metres (computeRpeFrames with
///    delta 1, all pairs; ground truth associated by nearest stamp within max_dt_s),
///    + rpe_rot_weight * rotational RPE RMSE in degrees (0 by default: the paper's translation only).
#pragma once

#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/core/params.hpp"
#include "rgbdvo/core/trajectory.hpp"
#include "rgbdvo/tuner/window.hpp"

#include <array>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

namespace rgbdvo {

enum class WindowFitness { kSelfSupervised, kRpe };
const char* toString(WindowFitness f);
/// "self" | "rpe"; throws std::invalid_argument otherwise.
WindowFitness parseWindowFitness(const std::string& s);

struct FitnessOptions {
  WindowFitness kind = WindowFitness::kSelfSupervised;
  double target_survivors = 250;   ///< N*, survivors of both RANSAC loops a frame should keep
  double w_shortfall = 1.0;
  int demanding_below = 0;         ///< frames with fewer live survivors make up D (0 = all frames)
  double w_residual = 0.25;
  double residual_scale_m = 0.01;  ///< r0, metres
  double w_consistency = 0.5;
  double consistency_t_m = 0.01;   ///< t0, metres
  double consistency_deg = 0.5;    ///< a0, degrees
  int consistency_stride = 3;      ///< L, frames between directly matched pairs (>= 1)
  double w_cost = 0.05;
  double cost_keypoints = 3000;    ///< K0, keypoints with depth per frame
  // kRpe
  Trajectory ground_truth;         ///< camera-to-world, seconds (TUM)
  double max_dt_s = 0.02;          ///< ground-truth association tolerance, seconds
  double rpe_rot_weight = 0;       ///< metres per degree of rotational RPE added to the fitness
  /// Per frame, at most this many floor keypoints (the strongest by response) take part
  /// (0 = all). Matching tables cost O(n^2): a textured frame detected at a low floor holds
  /// thousands, while the low-texture frames the tuner is for hold few. A candidate whose tau_A
  /// is below a capped frame's K-th response sees that frame's K strongest keypoints.
  int max_keypoints = 1000;

  /// Empty when valid, else "field = value: rule".
  std::string validate() const;
};

/// The `k` strongest keypoints of `all` (ties at the k-th response kept), as a fresh set:
/// source_index is the identity, so selectByResponse and DistanceTable work on it as on a
/// detection. Returns `all` itself when it holds at most k (or k <= 0).
std::shared_ptr<const FrameFeatures> strongest(const std::shared_ptr<const FrameFeatures>& all, int k);

/// A candidate's score and its parts (for events, tests and the benchmark).
struct WindowScore {
  double fitness = std::numeric_limits<double>::infinity();
  double shortfall = 1, residual = 1, consistency = 1, cost = 0;  ///< S, R, C, K (self-supervised)
  double shortfall_all = 1;       ///< S over all tracked frames (not only the demanding ones)
  double rpe_trans_m = 0, rpe_rot_deg = 0;                        ///< kRpe only
  std::vector<int> survivors;     ///< s_i of tracked frames 1..n-1
  double mean_survivors = 0;
  int tracked = 0;                ///< frames 1..n-1 with status kSuccess
  int failed = 0;                 ///< frames 1..n-1 that failed
  int direct_pairs = 0, direct_failed = 0;
  std::string error;              ///< why the fitness is +inf, if it is
};

/// Distance tables between consecutive live frames, built ahead of a job (between jobs, on the
/// tuner's thread) and shared by every job whose window holds the pair. Keyed by the two
/// frames' seq; valid for the live AKAZE settings and the evaluator's max_keypoints cap with
/// which they were built (`cap`). Thread-safe; keeps the newest `capacity` tables.
class TableCache {
 public:
  explicit TableCache(size_t capacity = 32) : capacity_(capacity) {}
  std::shared_ptr<const DistanceTable> find(uint64_t seq_a, uint64_t seq_b, const AkazeKey& key, int cap) const;
  void put(uint64_t seq_a, uint64_t seq_b, const AkazeKey& key, int cap, std::shared_ptr<const DistanceTable> t);
  size_t size() const;
  uint64_t hits() const;

 private:
  using Key = std::tuple<uint64_t, uint64_t, AkazeKey, int>;
  const size_t capacity_;
  mutable std::mutex mu_;
  std::map<Key, std::shared_ptr<const DistanceTable>> tables_;
  mutable uint64_t hits_ = 0;
};

class WindowEvaluator {
 public:
  /// `frames`: a window snapshot, oldest first, at least 2 frames, each with a detection.
  /// Throws std::invalid_argument otherwise, or when `opt` is invalid.
  /// `cache`, when given, is looked up (and filled) for tables between frames at their own live
  /// AKAZE settings.
  WindowEvaluator(std::vector<WindowFrame> frames, const CameraIntrinsics& cam, FitnessOptions opt,
                  std::shared_ptr<TableCache> cache = nullptr);

  /// Lowest tau_A a candidate may have: the highest detection floor among the frames.
  double floorTau() const { return floor_tau_; }
  /// True when every frame kept its raw frame (candidates may then change AKAZE settings).
  bool canRedetect() const { return can_redetect_; }
  int frames() const { return static_cast<int>(frames_.size()); }
  uint64_t firstSeq() const { return frames_.front().seq; }
  uint64_t lastSeq() const { return frames_.back().seq; }

  /// Scores `p`. Thread-safe (caches are shared between calls). Throws std::invalid_argument
  /// when p is invalid, its tau_a is below floorTau(), or it needs a re-detection that no raw
  /// frame allows; std::exception from OpenCV propagates (the caller scores +inf).
  WindowScore score(const VoParams& p) const;

  /// Frames whose detection for p's AKAZE settings is not cached yet (each costs one AKAZE run).
  int missingDetections(const VoParams& p) const;

  struct Stats {
    int detections = 0;      ///< detections made (for another AKAZE setting, or of frames the live VO tracked by optical flow)
    double detect_ms = 0;    ///< their total time
    int tables = 0;          ///< distance tables built
    double tables_ms = 0;    ///< their total time
    int cached_tables = 0;   ///< tables taken from the TableCache
  };
  Stats stats() const;

 private:
  struct DetSlot {
    std::once_flag once;
    std::shared_ptr<const FrameFeatures> features;
  };
  struct TableSlot {
    std::once_flag once;
    std::shared_ptr<const DistanceTable> table;
  };
  std::shared_ptr<const FrameFeatures> detection(int i, const AkazeKey& key, const VoParams& p) const;
  const DistanceTable& table(int i, int j, const AkazeKey& key, const VoParams& p) const;
  int indexOf(uint64_t seq) const;

  std::vector<WindowFrame> frames_;
  std::vector<std::shared_ptr<const FrameFeatures>> live_;  // frames_[i].detection, capped
  std::shared_ptr<TableCache> cache_;
  CameraIntrinsics cam_;
  FitnessOptions opt_;
  double floor_tau_ = 0;
  bool can_redetect_ = false;
  mutable std::mutex mu_;
  mutable std::map<std::pair<int, AkazeKey>, std::shared_ptr<DetSlot>> dets_;
  mutable std::map<std::tuple<int, int, AkazeKey>, std::shared_ptr<TableSlot>> tables_;
  mutable Stats stats_;
};

}  // namespace rgbdvo
