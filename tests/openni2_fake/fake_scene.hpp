/// Deterministic RGB-D scene served by the synthetic OpenNI2 device (tests only).
///
/// A camera moves on a smooth known trajectory inside a textured box room (4 x 3 x 4.5 m) with
/// one textured box standing in it. Every face carries a procedural texture (value noise plus
/// hashed disks, so AKAZE finds blobs), precomputed once per process. Frames are a pure function
/// of the time t (seconds) and the image size, so a test can render the frame a device should
/// have served and compare.
///
/// Frames: world and camera both +X right, +Y down, +Z forward (camera.hpp convention);
/// T_world_cam maps camera points into the world. Pinhole: fx = 525 * w / 640,
/// fy = 525 * h / 480, cx = (w - 1) / 2, cy = (h - 1) / 2 (so hfov = 2 atan((w / 2) / fx)).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace rgbdvo::fake {

/// Focal length in pixels for an image `w` pixels wide (and `h` high for fy).
inline double fakeFx(int w) { return 525.0 * w / 640.0; }
inline double fakeFy(int h) { return 525.0 * h / 480.0; }

/// Ground-truth camera pose at time t_s (seconds since the device started streaming).
Eigen::Isometry3d fakeTrajectory(double t_s);

/// The textured room. Construction builds the textures (about 0.2 s); rendering is const and
/// thread-safe.
class FakeScene {
 public:
  FakeScene();
  ~FakeScene();
  FakeScene(const FakeScene&) = delete;
  FakeScene& operator=(const FakeScene&) = delete;

  /// Renders the view of fakeTrajectory(t_s) at w x h. depth_m: w*h floats, z along the optical
  /// axis in metres (0 = no surface); rgb: w*h*3 bytes in R, G, B order. Either may be null.
  void render(double t_s, int w, int h, float* depth_m, uint8_t* rgb) const;

  /// The process-wide instance (built on first use).
  static const FakeScene& instance();

 private:
  struct Face;
  std::vector<Face>* faces_;
};

}  // namespace rgbdvo::fake
