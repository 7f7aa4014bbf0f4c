/// The on-line tuner's window: a ring buffer of the most recent processed frames with what the
/// live odometry already computed for them.
///
/// Per frame it keeps Odometry::lastDetection() (every keypoint detected at the detection floor,
/// VoParams::detect_floor_tau, shared and immutable), so that a tuning job never detects again
/// what the VO did: a candidate's keypoints at any tau_A >= floor are selectByResponse() of it.
/// The raw frame is kept only when the job may need a re-detection (a second AKAZE knob that
/// changes the scale space, see tuner/window_evaluator.hpp); it shares the source's image buffers
/// (cv::Mat reference counting), so a source must not overwrite a delivered frame's pixels.
///
/// Thread-safe: push() on the VO thread, snapshot() on a tuning job; both only copy shared
/// pointers and a few numbers under a mutex (microseconds).
#pragma once

#include "rgbdvo/core/features.hpp"
#include "rgbdvo/core/frame.hpp"
#include "rgbdvo/core/odometry.hpp"

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <vector>

namespace rgbdvo {

/// One processed frame as the window holds it.
/// AKAZE settings that shape a detection besides its threshold: octaves, sublevels, diffusivity,
/// decimate. A detection serves another parameter set only when these are equal.
using AkazeKey = std::array<int, 4>;
AkazeKey akazeKey(const VoParams& p);
/// `p` with the AKAZE settings of `k`.
VoParams withAkaze(VoParams p, const AkazeKey& k);

struct WindowFrame {
  uint64_t seq = 0;
  int64_t utime = 0;                               ///< capture time, microseconds
  std::shared_ptr<const FrameFeatures> detection;  ///< Odometry::lastDetection() of this frame
  /// AKAZE settings the detection was made with (the live parameters of that frame).
  AkazeKey akaze = akazeKey(VoParams{});
  std::shared_ptr<const Frame> frame;              ///< raw frame, or nullptr when not kept
  VoStatus status = VoStatus::kFirstFrame;         ///< the live VO's outcome
  int survivors = 0;                               ///< live n_loop2
  int params_version = 0;                          ///< live parameter version of the frame

  /// Threshold a tuning job detects this frame at when it has no `detection` (an optical-flow
  /// frame of the keyframe method: the live VO did not detect it); `frame` is then kept.
  double detect_tau = 0;

  /// Floor threshold of `detection` (detect_tau when there is none).
  double floorTau() const { return detection ? detection->tau_a : detect_tau; }
};

class FrameWindow {
 public:
  /// Keeps the last `capacity` frames (>= 2). Throws std::invalid_argument otherwise.
  explicit FrameWindow(size_t capacity);

  /// Appends a frame, evicting the oldest when full. A frame with neither a detection nor its raw
  /// frame is ignored (it could not be evaluated). Frames must come in increasing seq.
  void push(WindowFrame f);
  /// The frames, oldest first (copies of shared pointers; the window may move on meanwhile).
  std::vector<WindowFrame> snapshot() const;
  size_t size() const;
  size_t capacity() const { return capacity_; }
  void clear();

 private:
  const size_t capacity_;
  mutable std::mutex mu_;
  std::deque<WindowFrame> frames_;
};

}  // namespace rgbdvo
