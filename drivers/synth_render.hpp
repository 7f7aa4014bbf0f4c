/// Synthetic bench, renderer and sensor model: per-pixel analytic ray casting of a Scene through
/// a pinhole camera (optionally with the camera's lens distortion), anti-aliased, then a
/// Kinect-like depth model and a colour noise / exposure / motion-blur model.
///
/// Camera frame as everywhere in rgbdvo: +Z forward, +X right, +Y down; T_world_cam maps camera
/// points into the world. Rendering is a pure function of its inputs, so the output does not
/// depend on the number of threads; the sensor noise is drawn from a counter-based hash of
/// (seed, frame, pixel), so it does not either.
#pragma once

#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/drivers/synth_scene.hpp"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <vector>

namespace rgbdvo::synth {

/// Per-pixel ray directions of a camera, (x, y, 1) in the camera frame, from the pixel centres
/// (with distortion removed when the camera has any).
class RayTable {
 public:
  explicit RayTable(const CameraIntrinsics& cam);
  const CameraIntrinsics& camera() const { return cam_; }
  /// Direction (x, y, 1) through pixel (u, v) (integer = centre); bilinear between centres.
  Eigen::Vector3d ray(double u, double v) const;
  const cv::Mat& table() const { return table_; }  ///< CV_32FC2: x, y of the ray at z = 1

 private:
  CameraIntrinsics cam_;
  cv::Mat table_;
};

struct RenderOptions {
  int threads = 1;        ///< worker threads (1 = the calling thread only)
  int aa_grid = 2;        ///< pixels on a silhouette edge are re-rendered with aa_grid^2 samples (1 = off)
};

/// Noise-free render of one view.
struct RenderedView {
  cv::Mat radiance;  ///< CV_32FC3, BGR, 1.0 = the full scale of an exposure gain of 1
  cv::Mat depth_m;   ///< CV_32FC1, z along the optical axis through the pixel centre, metres; 0 = no hit
  cv::Mat surface;   ///< CV_16UC1 surface id + 1 (0 = no hit)
  cv::Mat cos_inc;   ///< CV_32FC1 |cos| of the angle between the pixel ray and the surface normal
};

/// Renders `scene` seen from T_world_cam. `out`'s buffers are reused when their sizes match.
void renderView(const Scene& scene, const RayTable& rays, const Eigen::Isometry3d& T_world_cam, const RenderOptions& opt, RenderedView& out);

/// Kinect v1-like depth: noise in disparity (so sigma_z grows with z^2), spatially correlated
/// as the sensor's correlation window makes it, disparity quantisation, range limits, dropouts
/// at depth edges, projector shadows and grazing surfaces.
struct DepthModel {
  bool enabled = true;              ///< false: exact depth (rounded to raw units) inside [min_m, max_m], no noise or dropouts
  double sigma_coeff = 1.5e-3;      ///< delivered depth error, noise and quantisation together: sigma_z = sigma_coeff * z^2 (metres, z in metres)
  double baseline_m = 0.075;        ///< projector-camera baseline, metres (disparity = baseline * fx / z)
  double disparity_step_px = 0.125; ///< disparity quantisation step, pixels (Kinect: 1/8 px; 0 = none)
  double corr_sigma_px = 2.0;       ///< the correlated part of the disparity noise is white noise blurred by a Gaussian of this sigma, pixels
  double corr_fraction = 0.8;       ///< share of the noise variance in the correlated part (the rest is per pixel)
  double min_m = 0.5;               ///< nearer: no return, metres
  double max_m = 4.5;               ///< farther: no return, metres
  double grazing_cos_drop = 0.17;   ///< |cos incidence| below this: no return (about 80 degrees)
  double grazing_cos_ramp = 0.35;   ///< between drop and ramp: dropout probability falls linearly to 0
  double edge_jump_m = 0.04;        ///< a 4-neighbour deeper by more than this + 2% of z marks a depth edge
  double edge_drop_prob = 0.7;      ///< dropout probability on an edge pixel (its 8-neighbours: half of it)
  bool projector_shadow = true;     ///< no return where the projector (at +X of the camera) is occluded
  double speckle_drop_prob = 0.002; ///< random isolated dropouts

  /// Disparity noise before quantisation, pixels: what is left of sigma_coeff * baseline * fx
  /// after the quantisation's own step^2 / 12 (0 if quantisation alone exceeds it).
  double disparityNoisePx(double fx) const;
  /// Standard deviation of the delivered depth at true depth z (noise, disparity quantisation and
  /// rounding to raw units of 1 / depth_scale metres), metres.
  double sigma(double z_m, double fx, double depth_scale = 5000.0) const;
};

/// Colour sensor: exposure gain, vignetting, shot + read noise, 8-bit quantisation.
struct ColourModel {
  bool enabled = true;         ///< false: no noise (gain and vignetting still apply)
  double read_sigma = 1.5;     ///< 8-bit levels
  double shot_coeff = 0.02;    ///< variance added per level of signal (levels^2 per level)
  double vignetting = 0.15;    ///< relative darkening at the image corners
};

/// Simulates the depth sensor on a rendered view. `seed` and `frame` select the noise.
/// Returns CV_16UC1 raw depth (cam.depth_scale units per metre, 0 = no return).
cv::Mat simulateDepth(const RenderedView& v, const CameraIntrinsics& cam, const DepthModel& m, uint64_t seed, uint64_t frame, int threads = 1);

/// Simulates the colour sensor: `gain` scales the radiance (exposure); returns CV_8UC3 BGR.
cv::Mat simulateColour(const cv::Mat& radiance, double gain, const ColourModel& m, uint64_t seed, uint64_t frame, int threads = 1);

/// Rotational motion blur: every pixel averages `samples` bilinear samples of `radiance` along
/// the straight image path between where its ray pointed at the start and at the end of the
/// exposure. `R_mid_start` / `R_mid_end` map directions of the camera at the start / end of the
/// exposure into the camera at mid-exposure (the rendered one). Rotation only: the parallax of
/// the translation during the exposure is neglected; the arc is taken as a straight segment and
/// the image motion as constant over 8 x 8 pixel tiles.
cv::Mat rotationalBlur(const cv::Mat& radiance, const CameraIntrinsics& cam, const Eigen::Matrix3d& R_mid_start, const Eigen::Matrix3d& R_mid_end, int samples,
                       int threads = 1);

/// Runs fn(row_begin, row_end) over [0, rows) in blocks of 8 rows shared out among `threads`
/// threads (the calling thread is one of them). fn must not depend on which thread runs it.
void parallelRows(int rows, int threads, const std::function<void(int, int)>& fn);

/// splitmix64 finaliser, the counter-based hash behind every random draw of the sensor model.
uint64_t mix64(uint64_t x);

}  // namespace rgbdvo::synth
