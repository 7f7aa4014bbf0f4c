/// OpenNI2 frame source: a live device or an .oni recording.
#pragma once

#include "drivers/frame_source.hpp"

namespace rgbdvo {

/// "" = first device, a device URI, or a path ending in .oni. Throws SourceError.
std::unique_ptr<FrameSource> makeOpenni2Source(const std::string& arg, const SourceOptions& opt);

}  // namespace rgbdvo
