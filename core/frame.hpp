/// An RGB-D frame as every source delivers it and the odometry consumes it.
#pragma once

#include <opencv2/core.hpp>
#include <cstdint>
#include <string>

namespace rgbdvo {

struct Frame {
  uint64_t seq = 0;   ///< index in the stream, 0-based, consecutive as delivered by the source
  int64_t utime = 0;  ///< capture time, microseconds (TUM: seconds * 1e6 of the rgb stamp)
  /// Capture time of the depth image, microseconds; 0 = the same as utime. Sensors that do not
  /// synchronise the two streams (Kinect v1, TUM fr1: up to +-20 ms) differ.
  int64_t depth_utime = 0;
  cv::Mat rgb;        ///< CV_8UC3, BGR order (OpenCV's), registered to depth
  cv::Mat depth;      ///< CV_16UC1 raw depth, CameraIntrinsics::depth_scale units per metre, 0 = none
  std::string source_name;  ///< where it came from (file name, device), for messages only
};

/// Empty when the frame has the types and sizes the odometry requires, otherwise a message
/// naming what is wrong and what was expected (e.g. "depth 320x240 does not match rgb 640x480").
std::string validateFrame(const Frame& f, int expected_width = 0, int expected_height = 0);

}  // namespace rgbdvo
