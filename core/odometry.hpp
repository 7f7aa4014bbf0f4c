/// RGB-D visual odometry, two methods on the same AKAZE features with depth (VoParams::method).
///
/// **keyframe** (the default): each frame is matched (cross-checked Hamming) against the current
/// keyframe, not the previous frame, so drift accumulates per keyframe. A constant-velocity
/// prediction of T_kf_cur competes as a hypothesis in MSAC (3-pair Kabsch hypotheses scored by
/// the truncated error normalised by each pair's depth-noise variance, the best one kept and
/// refitted on its inliers), then a Gauss-Newton refinement minimises the Mahalanobis error under
/// the RGB-D noise model (core/robust_motion.hpp), drops pairs above refine_gate and refines again.
/// A frame whose refined inliers fall below kf_min_inliers becomes the new keyframe. When the
/// keyframe gives no motion, the previous frame is tried (and the frame becomes the keyframe);
/// when that fails too, the pose is carried by the motion prior (status says the frame failed).
///
/// **paper**: frame-to-frame after Kostusiak & Skrzypczynski (JAMRIS 2019), sec. 2.
///
/// Per frame: AKAZE keypoints with valid depth -> cross-checked matching against the reference
/// (previous good) frame -> RANSAC loop 1 (d_E1, Gamma_o1) on all matches -> RANSAC loop 2
/// (d_E2, Gamma_o2) on loop 1's survivors -> final Kabsch on loop 2's survivors ->
/// T_world_cur = T_world_ref * T_ref_cur.
///
/// A frame that fails (too few keypoints, matches or inliers) does not stop the stream: its
/// pose is held at the reference's pose (T_prev_cur = identity) and its status says why. The
/// reference is kept, so the next frame is matched against the last good frame and the motion
/// across the failed one is recovered. After `max_failed_streak` failures in a row the
/// reference is replaced by the newest frame with features (pose continuity is then lost and
/// the result's `reference_reset` says so).
///
/// Single-threaded, no I/O. Deterministic: frame seq s uses an RNG seeded with hash(seed, s),
/// so the same frames and parameters give the same trajectory bit for bit.
#pragma once

#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/core/features.hpp"
#include "rgbdvo/core/frame.hpp"
#include "rgbdvo/core/params.hpp"

#include <Eigen/Geometry>
#include <deque>
#include <functional>
#include <random>
#include <memory>
#include <optional>
#include <string>

namespace rgbdvo {

struct DepthPyramid;

/// Per-frame outcome, fovis-style.
enum class VoStatus {
  kSuccess = 0,             ///< motion estimated
  kFirstFrame,              ///< no reference yet: pose is the origin (or the initial pose)
  kInsufficientFeatures,    ///< fewer than min_inliers keypoints with valid depth
  kInsufficientMatches,     ///< fewer than min_inliers cross-checked matches
  kRansacFailed,            ///< no candidate reached Gamma_o within the allowed raises, or too few survivors
  kBadFrame,                ///< the frame failed validateFrame (wrong type/size); skipped
  /// Keyframe method: the frame's images equal the previous frame's bit for bit (a frozen camera
  /// driver): no new measurement, the pose is held and the tracking state left as it was.
  kRepeatedFrame,
};
const char* toString(VoStatus s);

/// What a successful keyframe-method estimate came from.
enum class MotionSource {
  kFeatures = 0,  ///< keypoint pairs with depth on both sides (tracked or matched)
  kDepth,         ///< the depth images alone (depth ICP): the image gave no motion
  kImage,         ///< the keyframe's 3-D points and their 2-D tracks in the frame (PnP): the frame has no depth there
};
const char* toString(MotionSource s);

/// Per-stage wall time of one frame, milliseconds.
struct StageTimesMs {
  double detect = 0;   ///< AKAZE detection + description (keyframe method: + optical-flow tracking)
  double depth = 0;    ///< depth check and back-projection
  double match = 0;    ///< cross-checked Hamming matching
  double ransac1 = 0;  ///< RANSAC loop 1
  double ransac2 = 0;  ///< RANSAC loop 2
  double refine = 0;   ///< final Kabsch
  double total = 0;
};

struct FrameResult {
  uint64_t seq = 0;
  int64_t utime = 0;
  VoStatus status = VoStatus::kFirstFrame;
  std::string reason;       ///< human-readable detail when status != kSuccess
  int n_detected = 0;       ///< AKAZE keypoints above tau_a
  int n_with_depth = 0;     ///< of those, with valid depth
  int n_matched = 0;        ///< cross-checked matches with the reference
  int n_loop1 = 0;          ///< survivors of RANSAC loop 1
  int n_loop2 = 0;          ///< survivors of RANSAC loop 2 (used by the final Kabsch)
  double d_e1_used_m = 0;   ///< loop 1 threshold after raises, metres
  double d_e2_used_m = 0;   ///< loop 2 threshold after raises, metres
  int raises1 = 0, raises2 = 0;
  double residual_rms_m = 0;  ///< RMS of final-Kabsch residuals over loop-2 survivors, metres
  bool reference_reset = false;
  uint64_t ref_seq = 0;     ///< seq of the reference (keyframe) this frame was matched against
  bool is_keyframe = false; ///< this frame became the reference that later frames are matched against
  int map_anchors = 0;      ///< earlier keyframes the keyframe adopted at this frame was refined against (local map)
  int params_version = 0;   ///< which parameter set was in force (incremented by setParams)
  /// Keyframe method: what the motion came from. For kDepth (depth ICP against frame ref_seq)
  /// and kImage (PnP against keyframe ref_seq) `reason` says why the features gave none and,
  /// for kDepth, which directions were left to the prior.
  MotionSource motion_source = MotionSource::kFeatures;
  int weak_directions = 0;  ///< of a depth-only estimate: directions the depth did not constrain (0..6)
  unsigned weak_axes = 0;   ///< bit i: axis i (tx ty tz rx ry rz, reference camera frame) mostly among them
  Eigen::Isometry3d T_ref_cur = Eigen::Isometry3d::Identity();    ///< maps current-frame points into the reference frame
  Eigen::Isometry3d T_world_cur = Eigen::Isometry3d::Identity();  ///< camera-to-world pose
  /// Keyframe method: covariance of T_ref_cur (camera frame), left perturbation ordered
  /// [translation (m); rotation (rad)]: T_true = D(delta) T_ref_cur, D = rotation exp([phi]x) then
  /// translation rho, delta = [rho; phi] (core/robust_motion.hpp, MotionCovariance). A tracked
  /// frame: the refinement's normal equations over its final inliers (weak directions inflated).
  /// A frame carried by the motion prior: the last tracked frame's covariance plus a process noise
  /// growing with the time since it. cov_valid is false for the first frame, a bad frame and the
  /// paper method.
  bool cov_valid = false;
  /// Host wall clock (microseconds since the Unix epoch) when the runtime received the frame
  /// from its source; 0 when not set (the odometry never sets or uses it).
  int64_t host_utime = 0;
  Eigen::Matrix<double, 6, 6> cov_ref_cur = Eigen::Matrix<double, 6, 6>::Zero();
  StageTimesMs times;

  /// Survivors of both RANSAC loops: the on-line tuner's trigger counts these.
  int survivors() const { return n_loop2; }
};

class Odometry {
 public:
  /// Optional replacement for brute-force matching (the tuner's cached distance table).
  using Matcher = std::function<std::vector<Match>(const FrameFeatures& ref, const FrameFeatures& cur, int max_hamming)>;

  /// Throws std::invalid_argument when the camera or params fail validation.
  Odometry(const CameraIntrinsics& cam, const VoParams& params);

  /// Runs the whole pipeline on a frame.
  FrameResult process(const Frame& f);
  /// Runs the pipeline from precomputed features (detection stage skipped; the cache path).
  FrameResult processFeatures(FrameFeatures features);

  /// New parameters take effect from the next frame. Throws std::invalid_argument if invalid.
  void setParams(const VoParams& p);
  const VoParams& params() const { return params_; }
  int paramsVersion() const { return params_version_; }
  const CameraIntrinsics& camera() const { return cam_; }

  void setMatcher(Matcher m) { matcher_ = std::move(m); }
  /// Optional replacement for extractFeatures(frame, camera, params) wherever the odometry
  /// detects (process() and keyframe jobs, which inherit it): the tuner's per-sequence detection
  /// memo. Unset (the default): extractFeatures itself. It must be thread-safe when keyframe
  /// jobs run on another thread.
  using Detector = std::function<FrameFeatures(const Frame& f, const VoParams& p)>;
  void setDetector(Detector d) { detector_ = std::move(d); }
  void setInitialPose(const Eigen::Isometry3d& T_world_cam) { T_world_ref_ = T_world_cam; }

  /// Features of the frame the next frame is matched against: the last good frame (paper) or
  /// the keyframe (keyframe method); nullptr before the first.
  const FrameFeatures* reference() const;
  const Eigen::Isometry3d& pose() const { return T_world_last_; }
  /// Everything the last process() detected: at detect_floor_tau when that is set, else at
  /// tau_a (nullptr before the first frame or after a bad frame). Shared, immutable.
  std::shared_ptr<const FrameFeatures> lastDetection() const { return last_detection_; }
  void reset();

  /// Keyframe method with optical flow and keyframe_delay > 0: a frame chosen as the next keyframe
  /// is adopted keyframe_delay frames later (the frame seq pendingKeyframeDue()). Its adoption
  /// (AKAZE on its images, depth synchronisation, and the local-map anchoring: matching against
  /// the earlier keyframes and the joint refinement) depends only on that frame, its tracked pose
  /// and the map as it was when the frame was chosen. keyframeJob() packs all of that into a
  /// self-contained job (empty when nothing is waiting or it was handed in already). A caller with
  /// a spare core may run it meanwhile and hand its result to provideKeyframe() before the due
  /// frame is processed; otherwise that frame's process() runs the same job inline. Either way
  /// the trajectory is the same, bit for bit.
  struct PreparedKeyframe;
  using KeyframeJob = std::function<std::shared_ptr<const PreparedKeyframe>()>;
  KeyframeJob keyframeJob() const;
  uint64_t pendingKeyframeDue() const;
  /// The parameters a detection is made with (tau_a at detect_floor_tau when that is set).
  VoParams detectionParams() const;
  /// The parameters a keyframe job detects with: tau_a itself (the floor is for process()).
  VoParams keyframeDetectionParams() const;
  /// Ignored unless it is the result of the waiting keyframe's job (a refused or late result
  /// costs only time: the due frame runs the job itself). A result made under parameters that
  /// have changed since serves only with its detection, when the new parameters detect the same
  /// way; the due frame redoes the rest.
  void provideKeyframe(std::shared_ptr<const PreparedKeyframe> prepared);
  /// AKAZE detections made by process() or handed in, since construction (precomputed features
  /// given to processFeatures are not counted).
  uint64_t detections() const { return detections_; }

 private:
  /// `grey_ms`: time already spent on `cur` when it holds only images.
  FrameResult processImpl(FrameFeatures cur, double grey_ms, const Frame* frame);
  FrameResult track(FrameFeatures cur, FrameResult r);
  /// The paper method without a reference: the frame becomes it (or fails for want of keypoints).
  FrameResult paperFirstFrame(FrameFeatures cur, FrameResult& r);
  /// The paper method's failed frame: pose held at the reference, which the frame replaces after
  /// max_failed_streak failures.
  FrameResult paperFailure(FrameFeatures& cur, FrameResult& r, VoStatus s, std::string why);
  /// `frame` (may be null) lets the keyframe method detect lazily when `cur` holds only images.
  FrameResult trackKeyframe(FrameFeatures cur, FrameResult r, const Frame* frame);
  /// AKAZE on the frame as process() does it (detect_floor_tau, lastDetection()).
  FrameFeatures detect(const Frame& f);
  std::shared_ptr<const FrameFeatures> detectFloor(const Frame& f) const;
  /// The keypoints of a floor detection that pass tau_a.
  FrameFeatures selectForParams(const FrameFeatures& all) const;

  /// Keyframe method: a reference's features with its pose and per-point covariances.
  struct Reference {
    FrameFeatures f;
    Eigen::Isometry3d T_world = Eigen::Isometry3d::Identity();
    std::vector<Eigen::Matrix3d> cov;
    std::vector<cv::Mat> pyramid;  ///< optical-flow pyramid of f.grey (built on first use)
    /// Its points were moved to the colour image's time (depth sync, rolling shutter); false for
    /// a keyframe made before any motion was known (the first frame, a reset).
    bool synced = true;
    /// Local map: the inlier pairs that anchored it to earlier keyframes, for the window
    /// adjustment: the keyframe's seq and (index there, index here).
    struct Link {
      uint64_t seq = 0;
      std::vector<std::pair<int, int>> pairs;
    };
    std::vector<Link> links;
  };
  /// A local map: earlier keyframes (newest last), without images, shared and immutable.
  using MapRefs = std::deque<std::shared_ptr<const Reference>>;

  /// A frame chosen as keyframe, adopted keyframe_delay frames later.
  struct Pending {
    FrameFeatures f;  ///< its detection, or only its images (then `frame` is kept to detect)
    Frame frame;
    Eigen::Isometry3d T_world = Eigen::Isometry3d::Identity();
    std::vector<cv::Mat> pyramid;
    Eigen::Isometry3d velocity = Eigen::Isometry3d::Identity();  ///< the motion into its frame, for depth sync
    int64_t velocity_dt_us = 0;
    uint64_t due_seq = 0;
    int params_version = 0;
    /// The local map the keyframe is adopted into: map_ and the keyframe it replaces, as they were
    /// when it was chosen (so that its job can run anywhere meanwhile).
    MapRefs map;
  };

  struct Estimate {
    bool ok = false;
    std::string why;
    VoStatus status = VoStatus::kRansacFailed;
    Eigen::Isometry3d T_ref_cur = Eigen::Isometry3d::Identity();
    int matched = 0, msac_inliers = 0, inliers = 0;
    double residual_rms_m = 0;
    double match_ms = 0, msac_ms = 0, refine_ms = 0;
    std::vector<std::pair<int, int>> pairs;  ///< (reference, current) keypoint indices of the refined inliers
    bool cov_ok = false;
    Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Zero();  ///< of T_ref_cur (FrameResult::cov_ref_cur)
  };
  /// Fills r's covariance: from `e` when tracked, else (null) the carried pose's (see FrameResult).
  void setCovariance(FrameResult* r, const Estimate* e);
  Estimate estimate(const Reference& ref, const FrameFeatures& cur, const std::vector<Eigen::Matrix3d>& cov_cur,
                    const Eigen::Isometry3d* prior, std::mt19937_64& rng) const;
  /// MSAC and refinement on given (reference, current) pairs.
  Estimate estimatePairs(const Reference& ref, const FrameFeatures& cur, const std::vector<Match>& pairs,
                         const std::vector<Eigen::Matrix3d>& cov_cur, const Eigen::Isometry3d* prior, std::mt19937_64& rng) const;
  /// The keyframe's keypoints tracked into `cur` by pyramidal Lucas-Kanade, seeded with the
  /// predicted T_kf_cur (none: zero flow), kept where the current depth is valid. `pairs` gets
  /// (keyframe index, tracked index); the current pyramid is returned for reuse as a keyframe's.
  /// `tracks2d`, when given, gets every track that passed the flow checks, with depth or not:
  /// (keyframe index, pixel in cur).
  FrameFeatures trackFlow(Reference& kf, const FrameFeatures& cur, const Eigen::Isometry3d* T_kf_cur_pred,
                          std::vector<Match>* pairs, std::vector<cv::Mat>* cur_pyramid,
                          std::vector<std::pair<int, cv::Point2f>>* tracks2d = nullptr) const;
  /// PnP of the keyframe's 3-D points against their 2-D tracks in the current frame (RANSAC, then
  /// iterative refinement from the best hypothesis), from the prior T_kf_cur; false (with `why`)
  /// when too few tracks agree.
  bool estimatePnp(const Reference& kf, const std::vector<std::pair<int, cv::Point2f>>& tracks,
                   const Eigen::Isometry3d& T_kf_cur_prior, Eigen::Isometry3d* T_kf_cur, int* inliers, std::string* why) const;
  std::vector<Eigen::Matrix3d> covariances(const FrameFeatures& f) const;
  /// Moves f's points to its colour image's time (depth offset, rolling shutter) under the
  /// constant velocity `velocity` over `dt_us` (T_prev_cur of one step).
  void syncDepth(FrameFeatures& f, const Eigen::Isometry3d& velocity, int64_t dt_us) const;
  /// Refines `e` again on its inlier pairs with the current frame's points re-synchronised.
  void refineAgain(const Reference& ref, const FrameFeatures& cur, const std::vector<Eigen::Matrix3d>& cov_cur, Estimate* e) const;
  /// Local map: the pose of the new keyframe `k` in its tracked frame (T_tracked_anchored) that
  /// fits it to the points of the earlier keyframes in `map` it matches (each verified by MSAC
  /// against k's tracked pose), refined jointly; identity when none anchors it. `anchors` gets
  /// how many did; stage times are added to `times`. With map_adjust_iterations, `links` gets
  /// their inlier pairs, and the poses of the map's keyframes (all but the oldest) are then
  /// adjusted together with k's over every link among them, and `map` gets the moved keyframes.
  Eigen::Isometry3d anchorToMap(const Reference& k, MapRefs* map, int* anchors, std::vector<Reference::Link>* links,
                                StageTimesMs* times) const;
  /// anchorToMap's joint refinement: k's pose in its tracked frame fitted to the points of the
  /// keyframes in `map` that anchor it (identity, no anchors and no links when none does).
  Eigen::Isometry3d refineOnMap(const Reference& k, const MapRefs& map, int* anchors, std::vector<Reference::Link>* links,
                                StageTimesMs* times) const;
  /// anchorToMap's window adjustment: k (at T_joint in its tracked frame) and the map's keyframes
  /// over every link among them; moved keyframes go into `map`. T_joint when it fails.
  Eigen::Isometry3d adjustWindow(const Reference& k, const Eigen::Isometry3d& T_joint, MapRefs* map,
                                 StageTimesMs* times) const;
  /// map_ with the keyframe (when it has keypoints) appended, oldest dropped beyond map_keyframes.
  MapRefs mapWithKeyframe() const;
  /// A deferred keyframe's adoption work: detection (unless pk.f has it), depth sync, covariances
  /// and anchoring to pk.map. Uses only cam_, params_, matcher_ and detector_.
  std::shared_ptr<const PreparedKeyframe> prepareKeyframe(const Pending& pk) const;
  /// Replaces the keyframe by `k`, anchored by T_tracked_anchored (when anchors > 0), and the map
  /// by `map`; the state downstream of k (last pose, previous pose, prediction) moves with the
  /// correction.
  void adoptKeyframe(Reference k, MapRefs map, const Eigen::Isometry3d& T_tracked_anchored, int anchors, FrameResult* r,
                     Eigen::Isometry3d* T_world_pred);
  /// adoptKeyframe with the anchoring done now, against mapWithKeyframe().
  void adoptKeyframeNow(Reference k, FrameResult* r, Eigen::Isometry3d* T_world_pred);
  /// The waiting keyframe is due: adopts its job's result (or prepares it now when there is none,
  /// or the parameters changed in a way its detection cannot serve).
  void adoptDueKeyframe(FrameResult* r, Eigen::Isometry3d* T_world_pred);
  /// The state that follows the first keyframe: no previous frame but the keyframe itself.
  void startAtFirstKeyframe();
  /// Whether `cur`'s grey and depth images equal the last processed frame's bit for bit.
  bool repeatsLastFrame(const FrameFeatures& cur) const;
  /// Depth ICP of `cur` against depth_ref_, from the prediction; T_world of the result in *T_world.
  struct DepthEstimate;
  DepthEstimate estimateDepth(const FrameFeatures& cur, const Eigen::Isometry3d& T_world_pred) const;

  // trackKeyframe's steps (core/keyframe_tracker.cpp), on one frame's working state.
  struct KeyframeStep;
  /// Detects `s.cur` (when it holds only images and a frame is given), adding the stage times.
  void ensureDetected(KeyframeStep& s);
  Reference makeReference(FrameFeatures f, const Eigen::Isometry3d& T_world, std::vector<Eigen::Matrix3d> cov,
                          std::vector<cv::Mat> pyramid) const;
  /// A repeated frame gets its result (true); any other is remembered for the next comparison.
  bool skipRepeatedFrame(KeyframeStep& s);
  /// The constant-velocity prediction of the frame's pose (and the last frame's time).
  void predictPose(KeyframeStep& s);
  /// No keyframe yet, deferred keyframes: the frame is published at the initial pose and its
  /// detection becomes the first keyframe's job (true when so).
  bool deferFirstKeyframe(KeyframeStep& s);
  /// No keyframe yet: the frame becomes the first one (or fails for want of keypoints); true then.
  bool startFirstKeyframe(KeyframeStep& s);
  /// The keyframe's points tracked into the frame by optical flow and the motion they give.
  void trackFlowStep(KeyframeStep& s);
  /// Detection and matching (against the keyframe, else the previous frame) when flow gave no
  /// estimate or too few inliers; the better estimate is kept, and its counts go into s.r.
  void detectAndMatchStep(KeyframeStep& s);
  /// Matching of the detected frame against the keyframe, then the previous frame.
  void matchStep(KeyframeStep& s);
  /// The image gave no motion: depth ICP against the depth reference (true when it succeeded).
  bool depthIcpStep(KeyframeStep& s);
  /// No depth either: PnP of the keyframe's points on their flow tracks (true when it succeeded).
  bool pnpStep(KeyframeStep& s);
  /// The frame failed: the pose is carried by the prior; after too many failures the frame
  /// becomes the keyframe.
  void failFrame(KeyframeStep& s, VoStatus status, std::string why);
  /// Why the step to T_world_cur is faster than max_speed_m_s allows ("" when it is not).
  std::string implausible(const KeyframeStep& s, const Eigen::Isometry3d& T_world_cur, int inliers) const;
  /// Moves f's points to its colour time with the motion from the last tracked frame to T_world_cur.
  void syncWith(const KeyframeStep& s, const Eigen::Isometry3d& T_world_cur, FrameFeatures* f) const;
  /// The points re-synchronised with the estimated motion and the estimate refined once more.
  void resyncAndRefine(KeyframeStep& s);
  /// The estimate becomes the frame's result.
  void acceptEstimate(KeyframeStep& s);
  /// Whether the frame should become a keyframe (too few inliers, an aged keyframe, or the
  /// previous frame served as the reference).
  bool wantsKeyframe(const KeyframeStep& s) const;
  /// The frame chosen as keyframe is adopted keyframe_delay frames later (pending_).
  void deferKeyframe(KeyframeStep& s);
  /// The frame becomes the fallback reference and, with new_kf, the keyframe.
  void updateReferences(KeyframeStep& s, bool new_kf);
  /// The velocity, the last tracked pose and time move to r's frame; the failure streak ends.
  void advanceTrackedState(const FrameResult& r, bool forward);

  CameraIntrinsics cam_;
  VoParams params_;
  int params_version_ = 0;
  Matcher matcher_;
  Detector detector_;
  std::optional<FrameFeatures> ref_;
  std::shared_ptr<const FrameFeatures> last_detection_;
  Eigen::Isometry3d T_world_ref_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_last_ = Eigen::Isometry3d::Identity();
  int failed_streak_ = 0;

  // Keyframe method state.
  std::optional<Reference> kf_;    ///< the keyframe
  MapRefs map_;                    ///< earlier keyframes, at most map_keyframes
  std::optional<Reference> prev_;  ///< the last frame with a motion estimate (fallback reference)
  Eigen::Isometry3d velocity_ = Eigen::Isometry3d::Identity();  ///< T_prev_cur of the last tracked step
  int64_t velocity_dt_us_ = 0;     ///< its time span (0: no velocity yet)
  Eigen::Isometry3d T_world_prev_ = Eigen::Isometry3d::Identity();  ///< pose of the last frame with a motion estimate
  int64_t prev_utime_ = 0;         ///< its capture time
  std::optional<Pending> pending_;
  std::shared_ptr<const PreparedKeyframe> provided_;  ///< handed-in result of the pending keyframe's job
  std::string no_first_keyframe_why_;  ///< why there is no first keyframe yet ("" = none refused)
  mutable uint64_t detections_ = 0;
  int64_t last_utime_ = 0;
  /// Keyframe method: the last processed frame's images (shared), for repeated-frame detection.
  cv::Mat last_grey_, last_depth_;
  uint64_t last_seq_ = 0;
  /// Depth ICP's reference: the last frame tracked by features, or a depth-only frame where the
  /// overlap with the previous reference ran short. Its pose moves with map corrections.
  struct DepthRef {
    uint64_t seq = 0;
    cv::Mat depth;  ///< shared, not copied
    Eigen::Isometry3d T_world = Eigen::Isometry3d::Identity();
    mutable std::shared_ptr<const DepthPyramid> pyramid;  ///< built on first use
  };
  std::optional<DepthRef> depth_ref_;
  bool cov_last_ok_ = false;  ///< cov_last_ holds the last tracked frame's covariance
  Eigen::Matrix<double, 6, 6> cov_last_ = Eigen::Matrix<double, 6, 6>::Zero();
};

/// Seed for the draws of frame `seq`: splitmix64 of (seed, seq).
uint64_t frameSeed(uint64_t seed, uint64_t seq);
/// T with its rotation projected back onto SO(3) (through a normalised quaternion).
Eigen::Isometry3d orthonormalised(const Eigen::Isometry3d& T);

}  // namespace rgbdvo
