#include "core/frame.hpp"

#include <sstream>

namespace rgbdvo {

std::string validateFrame(const Frame& f, int w, int h) {
  std::ostringstream os;
  auto size = [](const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); };
  if (f.rgb.empty()) os << "rgb image is empty";
  else if (f.rgb.type() != CV_8UC3) os << "rgb has " << f.rgb.channels() << " channel(s) of depth " << f.rgb.depth() << ", expected 8-bit 3-channel";
  else if (f.depth.empty()) os << "depth image is empty";
  else if (f.depth.type() != CV_16UC1) os << "depth is not 16-bit single-channel (type " << f.depth.type() << "), expected CV_16UC1";
  else if (f.depth.size() != f.rgb.size()) os << "depth " << size(f.depth) << " does not match rgb " << size(f.rgb);
  else if (w > 0 && h > 0 && (f.rgb.cols != w || f.rgb.rows != h)) os << "frame " << size(f.rgb) << " does not match camera " << w << "x" << h;
  return os.str();
}

}  // namespace rgbdvo
