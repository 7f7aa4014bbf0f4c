#include "core/camera.hpp"

#include <cmath>

#include <sstream>
#include <stdexcept>

namespace rgbdvo {

bool CameraIntrinsics::hasDistortion() const {
  for (double d : distortion)
    if (d != 0.0) return true;
  return false;
}

std::string CameraIntrinsics::validate() const {
  std::ostringstream os;
  // Written as !(in range) so that NaN fails every check.
  if (!(fx >= 1 && fx <= 1e5)) os << "camera.fx = " << fx << ": must be a finite focal length in [1, 100000] px";
  else if (!(std::abs(fy) >= 1 && std::abs(fy) <= 1e5))
    os << "camera.fy = " << fy << ": must be a finite focal length with |fy| in [1, 100000] px (negative: camera y up, as ICL-NUIM)";
  else if (width <= 0 || width > kMaxImageSide) os << "camera.width = " << width << ": must be in [1, " << kMaxImageSide << "]";
  else if (height <= 0 || height > kMaxImageSide) os << "camera.height = " << height << ": must be in [1, " << kMaxImageSide << "]";
  else if (!(cx >= 0 && cx < width)) os << "camera.cx = " << cx << ": must be in [0, width)";
  else if (!(cy >= 0 && cy < height)) os << "camera.cy = " << cy << ": must be in [0, height)";
  else if (!(rolling_shutter_ms >= 0 && rolling_shutter_ms <= 100))
    os << "camera.rolling_shutter_ms = " << rolling_shutter_ms << ": must be a finite time in [0, 100] ms";
  else if (!(depth_scale >= 1 && depth_scale <= 1e6))
    os << "camera.depth_scale = " << depth_scale << ": must be a finite number in [1, 1000000] (raw units per metre)";
  else
    for (size_t i = 0; i < distortion.size(); ++i)
      if (!(std::abs(distortion[i]) <= 1000)) {
        os << "camera.distortion[" << i << "] = " << distortion[i] << ": must be finite, |k| <= 1000";
        break;
      }
  return os.str();
}

std::vector<std::string> CameraIntrinsics::presetNames() {
  return {"ros_default", "tum_fr1", "tum_fr2", "tum_fr3", "kinect_v1", "xtion", "astra", "d435", "d455", "azure_kinect", "icl_nuim"};
}

CameraIntrinsics CameraIntrinsics::preset(const std::string& name) {
  CameraIntrinsics c;  // defaults are the ROS default
  if (name == "ros_default") return c;
  if (name == "tum_fr1") {
    c.fx = 517.3; c.fy = 516.5; c.cx = 318.6; c.cy = 255.3;
    c.distortion = {0.2624, -0.9531, -0.0054, 0.0026, 1.1633};
    return c;
  }
  if (name == "tum_fr2") {
    c.fx = 520.9; c.fy = 521.0; c.cx = 325.1; c.cy = 249.7;
    c.distortion = {0.2312, -0.7849, -0.0033, -0.0001, 0.9172};
    return c;
  }
  if (name == "tum_fr3") {
    c.fx = 535.4; c.fy = 539.2; c.cx = 320.1; c.cy = 247.6;
    return c;
  }
  // Nominal 640x480 pinholes of common sensors (no distortion, principal point at the image
  // centre) for depth registered to colour, from each maker's driver defaults or field of view. The
  // depth scale is that of the sensor's own SDK (1 mm units); TUM's PNGs use 5000 instead.
  if (name == "kinect_v1" || name == "xtion" || name == "astra" || name == "d435" || name == "d455" ||
      name == "azure_kinect") {
    c.depth_scale = 1000.0;
    if (name == "kinect_v1") c.fx = c.fy = 525.0;
    else if (name == "xtion") c.fx = c.fy = 570.3422;
    else if (name == "astra") c.fx = c.fy = 554.3;
    else if (name == "d435") c.fx = c.fy = 616.2;
    else if (name == "d455") c.fx = c.fy = 384.0, c.rolling_shutter_ms = 0.0;  // global-shutter colour
    else c.fx = c.fy = 320.0;
    return c;
  }
  if (name == "icl_nuim") {
    // ICL-NUIM's published camera, its negative fy included (POV-Ray renders with camera y up);
    // rendered images, so a global shutter.
    c.fx = 481.2; c.fy = -480.0;
    c.rolling_shutter_ms = 0.0;
    return c;
  }
  std::string known;
  for (const auto& n : presetNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("camera preset '" + name + "': unknown, expected one of " + known);
}

}  // namespace rgbdvo
