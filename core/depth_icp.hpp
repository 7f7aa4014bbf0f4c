/// Geometric motion from the depth images alone: projective point-to-plane ICP, coarse to fine.
///
/// The keyframe method falls back on it when the image cannot give a motion (too few keypoints
/// in the dark, a bare wall, motion blur) while the depth sensor still sees the scene. Each
/// level holds a vertex map (camera-frame points, metres) and a normal map of a block-averaged depth
/// image. A current-frame vertex moved by the estimate is projected into the reference's level
/// image; the reference vertex there is its partner when the two are near and their normals
/// agree. Gauss-Newton on SE(3) (left perturbation, [translation; rotation]) minimises the Huber
/// sum of the point-to-plane distances n_ref . (T p_cur - p_ref).
///
/// Degeneracy: a flat wall constrains only 3 of the 6 directions (the translation along its
/// normal and the two rotations about axes in its plane); a corridor leaves the translation along
/// it. Directions whose eigenvalue of the normal matrix is below `weak_ratio` times the largest
/// are not updated: they keep the prior's value, and the result says how many there were and
/// which canonical axes they mostly lie along.
///
/// Lens distortion is ignored (the depth is looked up at the raw pixel, as for keypoints).
#pragma once

#include "rgbdvo/core/camera.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace rgbdvo {

/// Vertex and normal maps of one depth image at `levels` resolutions (level l averages blocks of
/// 2^(first_level + l) pixels square, coarsest last).
struct DepthPyramid {
  struct Level {
    int step = 1;             ///< subsampling factor against the full image
    double fx = 0, fy = 0, cx = 0, cy = 0;
    cv::Mat vertices;         ///< CV_32FC3, camera frame, metres; z = 0 where there is no depth
    cv::Mat normals;          ///< CV_32FC3, unit, facing the camera; zero where undefined
    int valid = 0;            ///< pixels with a vertex and a normal
  };
  std::vector<Level> levels;  ///< finest first
  bool empty() const { return levels.empty() || levels.front().valid == 0; }
};

struct DepthIcpOptions {
  // Quarter to eighth resolution: on the renders (the prior 1.8 cm and 1.3 degrees off) as
  // accurate as half resolution and five times faster (7 ms against 36 ms a frame).
  int first_level = 2;                        ///< finest level's subsampling is 2^first_level
  int levels = 3;                             ///< number of levels
  std::vector<int> iterations{6, 8, 10};      ///< per level, finest first
  double max_distance_m = 0.08;               ///< association gate at the coarsest level (halved per finer level, at least 2 cm)
  double max_normal_angle_deg = 35.0;         ///< association gate on the normals' angle
  double huber_m = 0.01;                      ///< Huber bound on the point-to-plane distance
  double min_depth_m = 0.3, max_depth_m = 6.0;
  double max_normal_depth_step_m = 0.05;      ///< no normal across a depth discontinuity larger than this
  double weak_ratio = 2e-3;                   ///< eigenvalue ratio below which a direction is left to the prior
  double min_valid_fraction = 0.15;           ///< fewer associated pairs than this fraction of the frame's valid pixels fails
  int min_pairs = 300;                        ///< and at least this many at the finest level
};

/// Builds the pyramid of a CV_16UC1 depth image in `cam`'s depth units.
DepthPyramid buildDepthPyramid(const cv::Mat& depth, const CameraIntrinsics& cam, const DepthIcpOptions& opt);

struct DepthIcpResult {
  bool ok = false;
  std::string why;                                         ///< when !ok
  Eigen::Isometry3d T_ref_cur = Eigen::Isometry3d::Identity();
  int pairs = 0;                                           ///< associated pairs at the finest level, last iteration
  double valid_fraction = 0;                               ///< pairs / the current frame's valid pixels there
  double rms_m = 0;                                        ///< RMS point-to-plane distance over the pairs
  int weak_directions = 0;                                 ///< directions left to the prior (0..6)
  /// Bit i set: canonical axis i (tx, ty, tz, rx, ry, rz in the reference camera frame) lies
  /// mostly in the subspace left to the prior.
  unsigned weak_axes = 0;
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();  ///< J^T W J at the finest level
};

/// Motion of `cur` into `ref` (T_ref_cur) from T0 (the prior).
DepthIcpResult depthIcp(const DepthPyramid& ref, const DepthPyramid& cur, const Eigen::Isometry3d& T0,
                        const DepthIcpOptions& opt);

/// "tx ty" style names of the axes in `weak_axes` (empty for none).
std::string weakAxesString(unsigned weak_axes);

}  // namespace rgbdvo
