/// Synthetic RGB-D bench: rendered scenes with ground truth by construction.
#pragma once

#include "drivers/frame_source.hpp"

namespace rgbdvo {

/// Streams a named scenario ("textured", "fast-rotation", "low-texture", "lighting", ...).
/// Throws SourceError for an unknown name (the message lists the known ones).
std::unique_ptr<FrameSource> makeSynthSource(const std::string& scenario, const SourceOptions& opt);

}  // namespace rgbdvo
