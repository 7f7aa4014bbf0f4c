// Keyframe adoption: the deferred keyframe's self-contained job (prepareKeyframe) and adopting keyframes.
#include "core/odometry.hpp"

namespace rgbdvo {

struct Odometry::PreparedKeyframe {
  uint64_t seq = 0;
  int params_version = 0;
  bool ok = false;        ///< enough keypoints with depth to serve as the keyframe
  size_t n_with_depth = 0;  ///< keypoints with depth (of the detection, before anchoring)
  bool detected = false;  ///< AKAZE ran for it here
  Reference k;            ///< selected, synchronised, with covariances; T_world the tracked pose
  Eigen::Isometry3d T_tracked_anchored = Eigen::Isometry3d::Identity();
  int anchors = 0;
  StageTimesMs times;
  MapRefs map;  ///< the local map it is adopted into (its keyframes' poses adjusted with k's)
  /// What AKAZE found (before selection by tau_a) and the settings it ran with: when new
  /// parameters arrive while the job runs and detect the same way, the due frame redoes only the
  /// selection and the anchoring.
  std::shared_ptr<const FrameFeatures> all;
  VoParams detected_with;
};

std::shared_ptr<const Odometry::PreparedKeyframe> Odometry::prepareKeyframe(const Pending& pk) const {
  auto out = std::make_shared<PreparedKeyframe>();
  out->seq = pk.f.seq;
  out->params_version = pk.params_version;
  out->map = pk.map;
  FrameFeatures f;
  if (pk.f.has_detection) {
    f = pk.f;
  } else {
    // At tau_a itself, not at detect_floor_tau: a keyframe's detection serves the odometry only
    // (the on-line tuner scores the frames process() detects), and the floor would triple the
    // keypoints a keyframe job describes and lifts.
    ++detections_;
    out->detected_with = keyframeDetectionParams();
    out->all = std::make_shared<const FrameFeatures>(detector_ ? detector_(pk.frame, out->detected_with)
                                                               : extractFeatures(pk.frame, cam_, out->detected_with));
    out->detected = true;
    f = *out->all;
    out->times.detect += out->all->detect_ms;
    out->times.depth += out->all->depth_ms;
  }
  out->n_with_depth = f.size();
  if (f.size() < params_.min_inliers) return out;
  // Moved to its capture time with the motion of its own frame.
  if (pk.velocity_dt_us > 0) syncDepth(f, pk.velocity, pk.velocity_dt_us);
  out->k.f = std::move(f);
  out->k.T_world = pk.T_world;
  out->k.cov = covariances(out->k.f);
  out->T_tracked_anchored = anchorToMap(out->k, &out->map, &out->anchors, &out->k.links, &out->times);
  out->ok = true;
  return out;
}

Odometry::KeyframeJob Odometry::keyframeJob() const {
  // A tuner's matcher (a cache shared with the caller) stays on this thread.
  if (!pending_ || provided_ || matcher_) return {};
  Pending pk = *pending_;
  pk.pyramid.clear();
  pk.params_version = params_version_;
  // A worker with this odometry's camera and parameters and no state: the job touches nothing here.
  auto w = std::make_shared<Odometry>(cam_, params_);
  w->detector_ = detector_;
  std::shared_ptr<const Odometry> worker = std::move(w);
  return [worker, pk = std::move(pk)]() { return worker->prepareKeyframe(pk); };
}

void Odometry::provideKeyframe(std::shared_ptr<const PreparedKeyframe> prepared) {
  // A result made under earlier parameters is kept too: its detection may still serve.
  if (pending_ && prepared && prepared->seq == pending_->f.seq && !provided_) {
    if (prepared->detected) ++detections_;
    provided_ = std::move(prepared);
  }
}

void Odometry::adoptKeyframe(Reference k, MapRefs map, const Eigen::Isometry3d& T_tracked_anchored, int anchors,
                             FrameResult* r, Eigen::Isometry3d* T_world_pred) {
  map_ = std::move(map);
  r->map_anchors = anchors;
  if (anchors > 0) {
    // The recent state was estimated from the same tracked chain as k: it moves with k, by the
    // world-frame correction D. Each pose is re-orthonormalised: Isometry3d::inverse() assumes an
    // exact rotation, and products of corrections would otherwise let rounding grow.
    const Eigen::Isometry3d anchored = orthonormalised(k.T_world * T_tracked_anchored);
    const Eigen::Isometry3d D = orthonormalised(anchored * k.T_world.inverse());
    k.T_world = anchored;
    T_world_last_ = orthonormalised(D * T_world_last_);
    T_world_prev_ = orthonormalised(D * T_world_prev_);
    if (T_world_pred) *T_world_pred = orthonormalised(D * *T_world_pred);
    if (depth_ref_) depth_ref_->T_world = orthonormalised(D * depth_ref_->T_world);
  }
  kf_ = std::move(k);
}

void Odometry::adoptKeyframeNow(Reference k, FrameResult* r, Eigen::Isometry3d* T_world_pred) {
  MapRefs map = mapWithKeyframe();
  int anchors = 0;
  std::vector<Reference::Link> links;
  const Eigen::Isometry3d T = anchorToMap(k, &map, &anchors, &links, &r->times);
  k.links = std::move(links);
  adoptKeyframe(std::move(k), std::move(map), T, anchors, r, T_world_pred);
}

void Odometry::startAtFirstKeyframe() {
  kf_->synced = false;
  prev_ = kf_;
  T_world_prev_ = kf_->T_world;
  prev_utime_ = kf_->f.utime;
  if (params_.depth_icp) depth_ref_ = DepthRef{kf_->f.seq, kf_->f.depth, kf_->T_world, nullptr};
}

void Odometry::adoptDueKeyframe(FrameResult* r, Eigen::Isometry3d* T_world_pred) {
  // The deferred keyframe is due: its detection (handed in, or made now), moved to its capture
  // time with the motion of its own frame.
  Pending pk = std::move(*pending_);
  pending_.reset();
  std::shared_ptr<const PreparedKeyframe> prep = std::move(provided_);
  provided_.reset();
  std::vector<cv::Mat> pyramid = std::move(pk.pyramid);
  if (!prep || prep->seq != pk.f.seq || prep->params_version != params_version_) {
    pk.params_version = params_version_;
    if (prep && prep->seq == pk.f.seq && prep->all && prep->detected_with.tau_a <= params_.tau_a &&
        sameDetection(prep->detected_with, keyframeDetectionParams())) {
      // Parameters changed while the job ran, and its detection (at a threshold no higher than
      // the new tau_a, same AKAZE settings) serves them: select and anchor again.
      const double detect_ms = prep->times.detect, depth_ms = prep->times.depth;
      pk.f = prep->detected_with.tau_a < params_.tau_a ? selectByResponse(*prep->all, params_.tau_a) : *prep->all;
      pk.f.detect_ms = prep->all->detect_ms;
      pk.f.depth_ms = prep->all->depth_ms;
      prep = prepareKeyframe(pk);
      r->times.detect += detect_ms;
      r->times.depth += depth_ms;
    } else {
      prep = prepareKeyframe(pk);
    }
  }
  MapRefs map = prep->map;
  r->times.detect += prep->times.detect;
  r->times.depth += prep->times.depth;
  r->times.match += prep->times.match;
  r->times.ransac1 += prep->times.ransac1;
  r->times.refine += prep->times.refine;
  if (prep->ok) {
    const bool first = !kf_;
    Reference k = prep->k;
    k.pyramid = std::move(pyramid);
    adoptKeyframe(std::move(k), std::move(map), prep->T_tracked_anchored, prep->anchors, r, T_world_pred);
    if (first) startAtFirstKeyframe();
    else prev_ = kf_;
    no_first_keyframe_why_.clear();
  } else if (!kf_) {
    // The candidate for the first keyframe had too few keypoints: the frames until one serves
    // have no reference, and say so (trackKeyframe reports them failed).
    no_first_keyframe_why_ = "no first keyframe yet: frame " + std::to_string(pk.f.seq) + " had " +
                             std::to_string(prep->n_with_depth) + " keypoints with depth, need " +
                             std::to_string(params_.min_inliers);
  }
}

}  // namespace rgbdvo
