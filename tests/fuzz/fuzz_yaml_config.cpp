// libFuzzer harness: the YAML loaders of config/ (parameter file, camera file, run config).
// Each input is written to a file and given to all three. Contract checked: each returns a
// valid result or throws ConfigError; no yaml-cpp exception, std::invalid_argument or other
// exception escapes, and whatever loads passes validation.
#include "config/config.hpp"
#include "fuzz_common.hpp"

using namespace rgbdvo;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::maybeWriteSeeds({
      "d_e1_m: 0.045\ngamma_o1: 0.6\nd_e2_m: 0.0045\ngamma_o2: 0.7\ntau_a: 0.0015\n",
      "params:\n  akaze_octaves: 4\n  seed: 18000000000000000000\n",
      "akaze_octaves: 4.6\nseed: 1e19\n",
      "tau_a: 0.001\ntau_a: 0.002\n",
      "camera:\n  preset: tum_fr1\n  width: 640\n  distortion: [0.1, 0, 0, 0, 0]\n",
      "fx: .inf\nfy: nan\nwidth: 1e12\nheight: 0x10\ndepth_scale: -1\n",
      "source: [a]\nlcm:\n  url: [1]\n",
      "source: tum:/x\nparams: op2\ncamera: ros_default\nruntime:\n  queue_capacity: 8\n  realtime: true\n"
      "lcm:\n  url: memq://\n  pose_channel: P\nonline_tuner:\n  enabled: true\n  window: 10\n  knob: octaves\n"
      "  cpu: auto\n  tau_lo: 0.0003\n  tau_hi: 0.004\n",
      "params: {tau_a: [1, 2]}\ncamera: {fx: {a: b}}\n",
      "? [a, b]\n: 1\n",
      "a: &x [*x]\n",
      "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]\n",
      "runtime: {queue_capacity: 1.9}\nonline_tuner: {nice: -21, opencv_threads: 99999999999999999999}\n",
  });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return 0;
  const std::filesystem::path p = fuzz::scratch() / "in.yaml";
  fuzz::writeBytes(p, data, size);
  try {
    const VoParams v = loadParamsFile(p.string());
    if (!validate(v).empty()) std::abort();
  } catch (const ConfigError&) {
  }
  try {
    const CameraIntrinsics c = loadCameraFile(p.string());
    if (!c.validate().empty()) std::abort();
  } catch (const ConfigError&) {
  }
  try {
    const RunConfig rc = loadRunConfig(p.string());
    if (!validate(rc.params).empty()) std::abort();
    if (rc.has_camera && !rc.camera.validate().empty()) std::abort();
  } catch (const ConfigError&) {
  }
  return 0;
}
