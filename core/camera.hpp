/// Pinhole camera model and depth scale for an RGB-D sensor.
///
/// Frame convention (as fovis, OpenCV): camera +Z forward, +X right, +Y down; pixel (u, v) with
/// u to the right and v down, (0, 0) at the centre of the top-left pixel.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace rgbdvo {

/// Largest image width or height accepted, pixels.
constexpr int kMaxImageSide = 8192;

/// Intrinsics of the (registered) colour/depth camera.
struct CameraIntrinsics {
  double fx = 525.0;  ///< focal length, pixels
  /// Focal length, pixels. Negative: the camera's y axis points up the image (ICL-NUIM's
  /// convention, its fy = -480). Back-projection and projection use the sign as given, so the
  /// points and the trajectory are in that camera frame, the one its ground truth is in.
  double fy = 525.0;
  double cx = 319.5;  ///< principal point, pixels
  double cy = 239.5;  ///< principal point, pixels
  int width = 640;    ///< image width, pixels
  int height = 480;   ///< image height, pixels
  /// Raw depth units per metre (TUM, Kinect via OpenNI at 1/5 mm: 5000; millimetre sensors: 1000).
  double depth_scale = 5000.0;
  /// OpenCV radial-tangential distortion k1 k2 p1 p2 k3; all zero means none. rgbdvo applies it
  /// only to keypoint coordinates before back-projection (the images are not rectified).
  std::array<double, 5> distortion{{0, 0, 0, 0, 0}};
  /// Colour rolling-shutter readout time, ms: row v is exposed at utime + readout (v/height - 1/2);
  /// 0 = global shutter. The default is the Kinect v1 / Xtion colour camera's (TUM fr1: best ATE
  /// at 15-25 ms); the synthetic bench renders a global shutter. The keyframe method moves each
  /// keypoint to the frame's time with its motion prior.
  double rolling_shutter_ms = 15.0;

  bool hasDistortion() const;

  /// Back-projects pixel (u, v) at depth z (metres, along +Z) into the camera frame.
  /// Precondition: distortion already removed from (u, v).
  Eigen::Vector3d backproject(double u, double v, double z_m) const {
    return {(u - cx) * z_m / fx, (v - cy) * z_m / fy, z_m};
  }
  /// Projects a camera-frame point (z > 0) to pixel coordinates (no distortion).
  Eigen::Vector2d project(const Eigen::Vector3d& p_cam) const {
    return {fx * p_cam.x() / p_cam.z() + cx, fy * p_cam.y() / p_cam.z() + cy};
  }

  /// Empty when valid, else a message naming the field, its value and the rule. Every value must
  /// be finite: fx and |fy| in [1, 1e5] px (fy < 0: see fy), width, height in [1, kMaxImageSide], cx in [0, width),
  /// cy in [0, height), depth_scale in [1, 1e6] raw units per metre, |distortion| <= 1000.
  std::string validate() const;

  /// Named presets: "ros_default" (525/525/319.5/239.5, what TUM recommends for its registered
  /// depth), "tum_fr1", "tum_fr2", "tum_fr3" (TUM calibrations, with distortion for fr1/fr2),
  /// and nominal 640x480 pinholes with 1 mm depth (depth_scale 1000) for "kinect_v1", "xtion",
  /// "astra" (OpenNI2), "d435", "d455" (RealSense, colour-aligned depth) and "azure_kinect"
  /// (2048x1536 colour mode scaled to 640x480, depth transformed to colour); "icl_nuim"
  /// (481.2 / -480 / 319.5 / 239.5, depth 5000 per metre, global shutter).
  /// Throws std::invalid_argument naming the preset and listing the known ones.
  static CameraIntrinsics preset(const std::string& name);
  static std::vector<std::string> presetNames();
};

}  // namespace rgbdvo
