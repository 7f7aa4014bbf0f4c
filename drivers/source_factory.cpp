#include "drivers/frame_source.hpp"
#include "drivers/synth_source.hpp"
#include "drivers/tum_source.hpp"
#ifdef RGBDVO_HAVE_OPENNI2
#include "drivers/openni2/openni2_source.hpp"
#endif

namespace rgbdvo {

std::unique_ptr<FrameSource> openSource(const std::string& spec, const SourceOptions& opt) {
  const auto colon = spec.find(':');
  if (colon == std::string::npos)
    throw SourceError("source '" + spec + "': expected tum:DIR, synth:NAME, openni2: or openni2:FILE.oni");
  const std::string kind = spec.substr(0, colon), arg = spec.substr(colon + 1);
  if (kind == "tum") return makeTumSource(arg, opt);
  if (kind == "synth") return makeSynthSource(arg, opt);
  if (kind == "openni2") {
#ifdef RGBDVO_HAVE_OPENNI2
    return makeOpenni2Source(arg, opt);
#else
    throw SourceError("source '" + spec + "': this build has no OpenNI2 support (configure with -DRGBDVO_WITH_OPENNI2=ON)");
#endif
  }
  throw SourceError("source '" + spec + "': unknown kind '" + kind + "', expected tum, synth or openni2");
}

}  // namespace rgbdvo
