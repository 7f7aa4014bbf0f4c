// rgbdvo synth: renders a synthetic scenario into a TUM-format folder.
#include "drivers/synth_sequence.hpp"
#include "tools/app/cli.hpp"

#include <chrono>
#include <cstdio>
#include <iostream>

using namespace rgbdvo;

namespace {

const char* kUsage =
    "usage: rgbdvo synth --scenario NAME --out DIR [--frames N] [--seed S] [--threads T]\n"
    "                    [--no-noise|--no-depth-noise|--no-colour-noise] [--no-exposure] [--blur-ms MS] [--camera PRESET] [--progress|--quiet]\n"
    "       rgbdvo synth --list\n"
    "Renders a synthetic RGB-D scenario with ground truth by construction into a TUM folder\n"
    "(rgb/, depth/, rgb.txt, depth.txt, associations.txt, groundtruth.txt, camera.yaml, synth.yaml).\n"
    "  --scenario NAME  one of the scenarios of --list\n"
    "  --frames N       number of frames at 30 Hz (default: the scenario's, 300)\n"
    "  --seed S         textures, motion phases and sensor noise follow from it (default 0)\n"
    "  --threads T      render threads (default: 2, or 1 on a single-core machine)\n"
    "  --no-noise       no colour noise, exact depth (range limits kept)\n"
    "  --no-depth-noise / --no-colour-noise   switch off one of the two\n"
    "  --no-exposure    ignore the scenario's exposure schedule\n"
    "  --blur-ms MS     rotational motion blur exposure time (default: the scenario's; 0 = off)\n"
    "  --camera PRESET  render with a camera preset (ros_default, tum_fr1, d435, ...; default ros_default)\n"
    "  --progress       show progress even when stderr is not a terminal; --quiet: never\n";

void list() {
  for (const auto& s : synth::scenarioList()) {
    std::printf("%-14s %s\n", s.name.c_str(), s.summary.c_str());
    if (!s.hard.empty()) std::printf("%-14s   hard segment: frames %d-%d (of %d): %s\n", "", s.hard.begin, s.hard.end - 1, s.default_frames, s.hard_what.c_str());
  }
}

int run(const std::vector<std::string>& argv) {
  if (cli::wantsHelp(argv)) {
    std::cout << kUsage;
    return 0;
  }
  const cli::Args a(argv, {"list", "no-noise", "no-depth-noise", "no-colour-noise", "no-exposure", "progress", "quiet"}, {"scenario", "out", "frames", "seed", "threads", "blur-ms", "camera"});
  if (a.flag("list")) {
    list();
    return 0;
  }
  if (!a.positional().empty()) throw cli::UsageError("unexpected argument '" + a.positional().front() + "'");
  const std::string name = a.require("scenario");
  try {
    synth::scenarioInfo(name);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(e.what());
  }
  const std::string out = a.require("out");
  synth::SequenceOptions o;
  const long long frames = a.getInt("frames", 0, 0, 10000000), seed = a.getInt("seed", 0), threads = a.getInt("threads", 0, 0, 256);
  if (frames < 0 || frames > 1000000) throw cli::UsageError("--frames " + std::to_string(frames) + ": expected 1..1000000");
  if (a.has("frames") && frames == 0) throw cli::UsageError("--frames 0: expected at least 1");
  if (seed < 0) throw cli::UsageError("--seed " + std::to_string(seed) + ": expected a non-negative integer");
  if (threads < 0 || threads > 64) throw cli::UsageError("--threads " + std::to_string(threads) + ": expected 1..64");
  o.frames = static_cast<int>(frames);
  o.seed = static_cast<uint64_t>(seed);
  o.threads = static_cast<int>(threads);
  o.noise = !a.flag("no-noise");
  o.depth.enabled = !a.flag("no-depth-noise");
  o.colour.enabled = !a.flag("no-colour-noise");
  o.exposure = !a.flag("no-exposure");
  if (a.has("blur-ms")) {
    o.motion_blur_ms = a.getDouble("blur-ms", 0);
    if (!(o.motion_blur_ms >= 0 && o.motion_blur_ms <= 100)) throw cli::UsageError("--blur-ms " + a.get("blur-ms") + ": expected 0..100");
  }
  if (a.has("camera")) {
    try {
      o.camera = CameraIntrinsics::preset(a.get("camera"));
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
  }

  const bool progress = !a.flag("quiet") && (a.flag("progress") || cli::stderrIsTty());
  const auto t0 = std::chrono::steady_clock::now();
  synth::Sequence seq(name, o);
  const auto t1 = std::chrono::steady_clock::now();
  double last_shown = -1;
  synth::writeTumFolder(seq, out, [&](int done, int total) {
    if (!progress) return;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (done < total && s - last_shown < 0.25) return;  // a few updates per second
    last_shown = s;
    std::fprintf(stderr, "\rsynth %s: %d/%d frames (%.1f frames/s)%s", name.c_str(), done, total, done / std::max(s, 1e-9), done == total ? "\n" : "");
    std::fflush(stderr);
  });
  const auto t2 = std::chrono::steady_clock::now();
  const double build_s = std::chrono::duration<double>(t1 - t0).count(), write_s = std::chrono::duration<double>(t2 - t1).count();
  std::printf("synth: wrote %d frames of '%s' (seed %llu) to %s: scene %.1f s, frames %.1f s (%.1f frames/s incl. PNG)\n", seq.size(), name.c_str(),
              static_cast<unsigned long long>(o.seed), out.c_str(), build_s, write_s, seq.size() / std::max(write_s, 1e-9));
  const synth::ScenarioInfo& info = seq.scenario().info();
  if (!info.hard.empty()) std::printf("synth: hard segment frames %d-%d: %s\n", info.hard.begin, info.hard.end - 1, info.hard_what.c_str());
  return 0;
}

const bool kReg = cli::registerCommand("synth", "render a synthetic RGB-D scenario (ground truth by construction) into a TUM folder", run);

}  // namespace
