/// TUM RGB-D folder replay (rgb.txt + depth.txt, or an associations file).
#pragma once

#include "rgbdvo/drivers/frame_source.hpp"

namespace rgbdvo {

/// Opens a TUM-format folder. Throws SourceError (missing folder or list, malformed list).
std::unique_ptr<FrameSource> makeTumSource(const std::string& dir, const SourceOptions& opt);

}  // namespace rgbdvo
