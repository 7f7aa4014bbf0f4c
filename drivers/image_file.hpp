/// Image files read without third-party console output.
#pragma once

#include <opencv2/core.hpp>

#include <string>

namespace rgbdvo {

/// How readImageFile converts the pixels, as cv::imread's flags of the same name.
enum class ImageRead { kColour, kUnchanged };

/// Reads an image file as cv::imread(path, IMREAD_COLOR or IMREAD_UNCHANGED) would, pixel for
/// pixel. PNG files are decoded by libpng with its error and warning handlers set here, so a
/// corrupt or truncated file gives `why` libpng's reason ("Read Error", "IDAT: CRC error", ...)
/// instead of a raw "libpng error:" line on stderr. Returns an empty Mat and sets `why` on
/// failure. Other formats go to cv::imread (their decoder's messages are its own).
cv::Mat readImageFile(const std::string& path, ImageRead mode, std::string* why);

}  // namespace rgbdvo
