/// Fast candidate evaluation: what does not depend on theta is computed once per sequence.
///
/// theta = (d_E1, Gamma_o1, d_E2, Gamma_o2, tau_A). Of a VO run's cost, AKAZE's scale space,
/// detection and descriptors, the depth check and back-projection, and the descriptor
/// distances do not depend on the RANSAC parameters, and depend on tau_A only through which
/// keypoints pass the threshold. So, per sequence:
///  - frames are loaded once (Sequence);
///  - AKAZE runs once per frame at the lowest tau_A of the search box (`tau_lo`), via
///    extractFeatures(frame, cam, p) with p.tau_a = tau_lo;
///  - a candidate gets selectByResponse(all, tau_a) per frame (the keypoints whose response
///    passes its tau_A) and runs Odometry::processFeatures, which skips detection;
///  - matching uses a DistanceTable per (reference, current) frame pair, plugged into the
///    odometry with setMatcher. The odometry matches against its reference frame, which is the
///    previous frame unless frames failed; tables for consecutive pairs are built up front, any
///    other pair's table lazily on first use and kept (thread-safe, built once).
/// Equivalence with a full re-run (Odometry::process on the frames at the same theta) is exact
/// whenever the keypoint sets agree; AKAZE's non-maximum suppression can make a direct
/// detection at tau_A differ slightly from the selection (tests/test_tuner_cache.cpp measures
/// how often and bounds the effect on the trajectory).
///
/// The cache is valid only for candidates that change nothing but theta, the RANSAC knobs,
/// max_hamming, min_inliers, max_failed_streak and the seed, and whose tau_A >= tau_lo
/// (`compatible()`); anything else (e.g. another AKAZE knob) is evaluated by a full re-run.
#pragma once

#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/core/features.hpp"
#include "rgbdvo/core/frame.hpp"
#include "rgbdvo/core/odometry.hpp"
#include "rgbdvo/core/params.hpp"
#include "rgbdvo/core/trajectory.hpp"
#include "rgbdvo/drivers/frame_source.hpp"
#include "rgbdvo/tuner/frame_model.hpp"
#include "rgbdvo/tuner/thread_pool.hpp"

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace rgbdvo {

/// A sequence in memory: frames as the source delivered them, and its ground truth.
struct Sequence {
  std::string name;  ///< folder name, for messages and tables
  std::string dir;
  CameraIntrinsics cam;
  std::vector<Frame> frames;   ///< a bad frame is kept with its seq/utime and empty images
  std::vector<std::string> bad_reason;  ///< per frame; "" = good
  Trajectory gt;               ///< empty when the folder has no groundtruth.txt
  bool images = true;          ///< false: images dropped after detection (only the cache can run it)
};

/// Reads a TUM folder through makeTumSource (drivers/tum_source.hpp) and DIR/groundtruth.txt
/// (the first `max_frames` frames when > 0). Throws SourceError / std::runtime_error naming the
/// folder or file; a source that reports kFailed mid-stream is an error too.
Sequence loadTumSequence(const std::string& dir, const SourceOptions& opt = {}, int max_frames = 0);

/// VO output of one run over a sequence.
struct VoRun {
  Trajectory est;                  ///< one pose per frame that is not a bad frame
  std::vector<FrameResult> frames; ///< per frame (including bad ones), when requested
  int tracked = 0;                 ///< frames with status kSuccess
  int failed = 0;                  ///< frames with a failure status (not counting the first / bad frames)
};

class DetectionMemo;

/// Per-sequence cache of the theta-independent work.
class SequenceCache {
 public:
  /// Detects every good frame of `seq` at `tau_lo` with `detect` (its tau_a is replaced),
  /// on `pool` when given (one frame per task), and builds the consecutive-pair distance tables.
  /// Throws std::invalid_argument when tau_lo is outside the parameter table's bounds.
  SequenceCache(std::shared_ptr<const Sequence> seq, const VoParams& detect, double tau_lo, ThreadPool* pool = nullptr);
  /// From features the caller already extracted with `detect` at `tau_lo` (the on-line tuner's
  /// window: features[i] for seq->frames[i], nullopt for a bad frame). seq->frames may then be
  /// placeholders without images (seq/utime only): only candidates compatible() with the cache
  /// can be evaluated (a full re-run would see bad frames). Builds the consecutive-pair tables.
  SequenceCache(std::shared_ptr<const Sequence> seq, std::vector<std::optional<FrameFeatures>> features,
                const VoParams& detect, double tau_lo, ThreadPool* pool = nullptr);

  const Sequence& sequence() const { return *seq_; }
  double tauLo() const { return tau_lo_; }
  int frames() const { return static_cast<int>(features_.size()); }
  /// Full feature set of frame i (detected at tau_lo), or nullptr for a bad frame.
  const FrameFeatures* features(int i) const { return features_[i] ? &*features_[i] : nullptr; }
  /// False for a cache built without detection (every candidate is then a replay or a full run).
  bool hasFeatures() const;
  /// The keyframe method's shared detections over this sequence (made on first call, at tau_lo
  /// with the cache's detection knobs); nullptr when the images were dropped.
  const DetectionMemo* detectionMemo() const;

  /// True when `p` can be evaluated from this cache (see the header comment); else `why` says what differs.
  bool compatible(const VoParams& p, std::string* why = nullptr) const;

  /// Cross-checked matches between subsets of two cached frames (the Odometry::Matcher).
  /// Exactly rgbdvo::crossCheckMatch(ref, cur, max_hamming). Thread-safe.
  std::vector<Match> match(const FrameFeatures& ref, const FrameFeatures& cur, int max_hamming) const;

  /// VO over the sequence from the cache. Precondition: compatible(p). Deterministic.
  VoRun run(const VoParams& p, bool keep_frames = false) const;

  struct Stats {
    double detect_s = 0;        ///< wall time of the detection pass
    double tables_s = 0;        ///< wall time of the up-front distance tables
    int tables = 0;             ///< distance tables built so far (up-front + lazy)
    int lazy_tables = 0;        ///< of those, built on demand (non-consecutive reference)
    size_t bytes = 0;           ///< memory of features + tables (approximate)
    int keypoints_total = 0;    ///< keypoints with depth at tau_lo, all frames
  };
  Stats stats() const;

 private:
  struct Table {
    std::once_flag once;
    DistanceTable table;
  };
  const Table& table(int ref_index, int cur_index) const;
  void checkSeqs(double tau_lo);
  void buildTables(ThreadPool* pool);
  int indexOf(uint64_t seq) const;

  std::shared_ptr<const Sequence> seq_;
  VoParams detect_;
  double tau_lo_;
  std::vector<std::optional<FrameFeatures>> features_;
  uint64_t seq0_ = 0;
  mutable std::mutex mu_;
  mutable std::map<std::pair<int, int>, std::unique_ptr<Table>> tables_;
  mutable Stats stats_;
  mutable std::once_flag memo_once_;
  mutable std::shared_ptr<DetectionMemo> memo_;
};

/// SequenceCache::compatible without a cache: can a cache detected with `detect` at `tau_lo`
/// serve `p`? Else `why` says what differs.
bool cacheServes(const VoParams& detect, double tau_lo, const VoParams& p, std::string* why = nullptr);

/// The keyframe method's AKAZE, shared by every candidate of a sequence: each frame is detected
/// once, on first use (thread-safe), at the search box's lowest tau_A with the base set's other
/// detection knobs, and a candidate gets the keypoints whose response passes its tau_A
/// (selectByResponse), as the paper's cache does. A replay through the memo equals a plain run
/// bit for bit when the candidate's tau_A is the memo's; above it, up to AKAZE's non-maximum
/// suppression (tests/test_tuner_cache.cpp bounds the ATE effect). A candidate the memo cannot
/// serve (another AKAZE knob, tau_A below tau_lo, a frame not of the sequence) is detected directly.
class DetectionMemo {
 public:
  DetectionMemo(std::shared_ptr<const Sequence> seq, const VoParams& detect, double tau_lo);
  /// For Odometry::setDetector.
  FrameFeatures detect(const Frame& f, const VoParams& p) const;
  bool serves(const VoParams& p) const { return cacheServes(detect_, tau_lo_, p); }
  int detected() const { return detected_.load(); }  ///< frames detected so far
  int served() const { return served_.load(); }      ///< detections answered from the memo

 private:
  struct Slot {
    std::once_flag once;
    FrameFeatures all;
  };
  std::shared_ptr<const Sequence> seq_;
  VoParams detect_;
  double tau_lo_;
  std::vector<std::unique_ptr<Slot>> slots_;
  mutable std::atomic<int> detected_{0}, served_{0};
};

/// Options of replayRun.
struct ReplayOptions {
  /// With `costs`: stop as soon as the modelled frame time over the whole sequence is certain to
  /// exceed `stop_above_ms` (> 0) whatever the remaining frames do (counts only grow).
  const FrameCosts* costs = nullptr;
  double stop_above_ms = 0;
  std::vector<double>* job_ms = nullptr;  ///< wall time of each keyframe job, when given
  const DetectionMemo* memo = nullptr;     ///< shared detections (else each frame is detected afresh)
};

/// A plain run of `p` over the frames in memory, as `rgbdvo run` makes it: Odometry::process per
/// frame, each keyframe job (Odometry::keyframeJob) run right after the frame that made it and
/// handed in with provideKeyframe (the runtime runs it on its second core; the trajectory is the
/// same bit for bit either way). `counts` gets the operation counts of the frame-time model.
/// Throws std::invalid_argument when the sequence's images were dropped.
VoRun replayRun(const Sequence& seq, const VoParams& p, bool keep_frames = false, ReplayCounts* counts = nullptr,
                const ReplayOptions& opt = {});

/// Median interval between consecutive frames' capture times, milliseconds (0 when unknown).
double frameIntervalMs(const Sequence& seq);

/// The reference: a full VO run on the frames (Odometry::process, detection included).
/// Throws std::invalid_argument when the sequence's images were dropped.
VoRun runFull(const Sequence& seq, const VoParams& p, bool keep_frames = false);

}  // namespace rgbdvo
