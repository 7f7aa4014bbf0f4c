// rgbdvo record-oni: records depth + colour from an OpenNI2 device into an .oni file.
#include "tools/app/cli.hpp"

#ifdef RGBDVO_HAVE_OPENNI2
#include "drivers/openni2/openni2_source.hpp"

#include <iostream>

namespace rgbdvo {
namespace {

const char* kHelp =
    "usage: rgbdvo record-oni --out FILE.oni [--source openni2:[URI][?options]] [--frames N] [--lossy-color]\n"
    "\n"
    "Records N depth+colour frame pairs (default 300) from an OpenNI2 device with openni::Recorder:\n"
    "depth lossless (16z), colour uncompressed unless --lossy-color (JPEG). The file plays back\n"
    "through `--source openni2:FILE.oni`. --source defaults to openni2: (the first device); its\n"
    "options (depth=, depth_format=, color=, registration=, sync=, timeout_ms=) are those of the\n"
    "openni2 source, see drivers/README_openni2.md.\n";

int run(const std::vector<std::string>& argv) {
  if (cli::wantsHelp(argv)) {
    std::cout << kHelp;
    return 0;
  }
  cli::Args args(argv, {"lossy-color"}, {"source", "out", "frames"});
  if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional().front() + "'");
  const std::string source = args.get("source", "openni2:");
  const std::string out = args.require("out");
  const long long frames = args.getInt("frames", 300, 1, 10000000);
  if (frames <= 0 || frames > 10000000) throw cli::UsageError("--frames = " + std::to_string(frames) + ": must be in [1, 10000000]");
  const int got = recordOni(source, out, static_cast<int>(frames), args.flag("lossy-color"));
  std::cout << "recorded " << got << " frame pairs from " << source << " to " << out << "\n";
  return 0;
}

const bool kReg = cli::registerCommand("record-oni", "record an .oni file from an OpenNI2 device (Kinect, Xtion)", run);

}  // namespace
}  // namespace rgbdvo
#endif
