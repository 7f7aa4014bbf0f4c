/// The body frame of bot_core.pose_t, and the camera-to-body extrinsic that takes rgbdvo's
/// camera poses there. Header-only, Eigen only: config/ parses the extrinsic, lcm/ applies it.
///
/// rgbdvo's odometry works in the camera's optical frame (x right, y down, z forward) and its
/// world is the first camera frame. bot_core.pose_t means the body (x forward, y left, z up) in
/// a local, z-up world. With T_body_cam (maps camera points into the body frame):
///
///   T_local_body(t) = T_body_cam * T_world_cam(t) * T_body_cam^-1
///
/// the local frame is the body frame at the first camera pose: its origin is where the body
/// started, x its initial heading, z up when the body started level.
#pragma once

#include <Eigen/Geometry>

namespace rgbdvo {

/// Camera mounted at the body origin looking along body x: camera x (right) = body -y,
/// camera y (down) = body -z, camera z (forward) = body x. The same as roll -90 deg, pitch 0,
/// yaw -90 deg with R = Rz(yaw) Ry(pitch) Rx(roll). The default T_body_camera.
inline Eigen::Isometry3d opticalToBody() {
  Eigen::Matrix3d R;
  R << 0, 0, 1,   //
      -1, 0, 0,   //
      0, -1, 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  return T;
}

/// R = Rz(yaw) Ry(pitch) Rx(roll), angles in radians (roll about x first, then pitch, then yaw).
inline Eigen::Matrix3d rotationFromRpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

/// T_local_body for a camera pose T_world_cam (see the header comment).
inline Eigen::Isometry3d bodyPose(const Eigen::Isometry3d& T_body_cam, const Eigen::Isometry3d& T_world_cam) {
  return T_body_cam * T_world_cam * T_body_cam.inverse();
}

}  // namespace rgbdvo
