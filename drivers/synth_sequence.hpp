/// Synthetic bench, sequence: a scenario rendered frame by frame through the sensor model, and
/// the TUM-folder writer behind `rgbdvo synth`.
#pragma once

#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/core/frame.hpp"
#include "rgbdvo/core/trajectory.hpp"
#include "rgbdvo/drivers/synth_render.hpp"
#include "rgbdvo/drivers/synth_scenario.hpp"

#include <functional>
#include <string>

namespace rgbdvo::synth {

struct SequenceOptions {
  int frames = 0;               ///< number of frames; 0 = the scenario's default
  uint64_t seed = 0;            ///< everything (textures, motion phases, sensor noise) follows from it
  int threads = 0;              ///< render threads; 0 = min(2, hardware threads)
  CameraIntrinsics camera;      ///< default: ros_default (525/525/319.5/239.5, 640x480, 5000 = 1 m)
  bool noise = true;            ///< false: no colour noise, exact depth without dropouts (range limits kept)
  bool exposure = true;         ///< false: ignore the scenario's exposure schedule (gain 1)
  double motion_blur_ms = -1;   ///< rotational motion blur exposure; < 0 = scenario default, 0 = off
  int aa_grid = 2;              ///< silhouette anti-aliasing samples per axis (1 = off)
  DepthModel depth;             ///< depth sensor model (`noise = false` disables it)
  ColourModel colour;           ///< colour sensor model (`noise = false` disables its noise)

  /// Empty when valid, else a message naming the field, its value and the rule.
  std::string validate() const;
};

class Sequence {
 public:
  /// Builds the scene (about 0.5 s). Throws std::invalid_argument for an unknown scenario or
  /// invalid options.
  Sequence(const std::string& scenario, const SequenceOptions& opt = {});

  int size() const { return frames_; }
  const Scenario& scenario() const { return scenario_; }
  const Scene& scene() const { return scene_; }
  const CameraIntrinsics& camera() const { return rays_.camera(); }
  const SequenceOptions& options() const { return opt_; }
  double motionBlurMs() const { return blur_ms_; }

  /// Frame i (0 <= i < size()): rendered, blurred, exposed, with sensor noise. Safe to call
  /// concurrently. Throws std::out_of_range for a bad index.
  Frame frame(int i) const;
  /// The noise-free render of frame i (exact depth, surface ids, incidence).
  void renderClean(int i, RenderedView& out) const;
  Eigen::Isometry3d pose(int i) const;
  /// Fraction of the pixels of frame i that see a textured (not deliberately blank) surface.
  double texturedFraction(int i) const;
  Trajectory groundTruth() const { return scenario_.groundTruth(frames_); }

 private:
  Scenario scenario_;
  SequenceOptions opt_;
  int frames_ = 0;
  int threads_ = 1;
  double blur_ms_ = 0;
  uint64_t noise_seed_ = 0;
  Scene scene_;
  RayTable rays_;
};

/// Writes `seq` as a TUM folder: rgb/T.png, depth/T.png (T = timestamp, seconds, 6 decimals),
/// rgb.txt, depth.txt, associations.txt, groundtruth.txt (writeTumTrajectory), camera.yaml
/// (loadCameraFile format, under `camera:`) and synth.yaml (scenario, seed, hard segment).
/// `progress(done, total)` is called after each frame. Throws std::runtime_error naming the
/// file that could not be written.
void writeTumFolder(const Sequence& seq, const std::string& dir, const std::function<void(int, int)>& progress = {});

}  // namespace rgbdvo::synth
