/// YAML loading of the camera, the VO parameters and the run settings.
///
/// Errors name the file, the line, the key, the value and the rule:
///   "op.yaml:3: gamma_o1 = 1.3: must be in [0.05, 0.99]"
///   "op.yaml:5: unknown key 'tau' (known: d_e1_m, gamma_o1, ...)"
#pragma once

#include "rgbdvo/config/online_settings.hpp"
#include "rgbdvo/core/camera.hpp"
#include "rgbdvo/core/params.hpp"

#include "rgbdvo/core/body_frame.hpp"

#include <stdexcept>
#include <string>

namespace rgbdvo {

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A parameters file: a flat map of paramTable() keys (or such a map under a `params:` key).
/// Keys absent from the file keep their value in `base`. Throws ConfigError.
VoParams loadParamsFile(const std::string& path, const VoParams& base = VoParams{});

/// "manual", "op1", "op2" (the paper's Table 2) or a YAML file path.
VoParams resolveParams(const std::string& name_or_file, const VoParams& base = VoParams{});

/// A camera file: `preset: NAME` and/or fx, fy, cx, cy, width, height, depth_scale,
/// distortion: [k1, k2, p1, p2, k3] (or the same under a `camera:` key). Throws ConfigError.
CameraIntrinsics loadCameraFile(const std::string& path);

/// The parameter set of `rgbdvo run` and `rgbdvo demo` when none is given (RunConfig::params'
/// default). config/rgbdvo.yaml states every default too; a test checks that it loads to
/// RunConfig{}.
inline constexpr const char* kDefaultParams = "keyframe";

/// Settings of `rgbdvo run` from a YAML config (see config/rgbdvo.yaml for every key).
struct RunConfig {
  std::string source;            ///< "tum:DIR", "synth:NAME", "openni2:..." ("" = from CLI)
  bool has_camera = false;       ///< camera given in the file (else the source's own)
  CameraIntrinsics camera;
  VoParams params = resolveParams(kDefaultParams);  ///< `params:` section, or `params: op2` / a file path
  /// `T_body_camera:` (translation + rpy_deg or quaternion_wxyz): the camera-to-body extrinsic
  /// applied to the LCM poses (core/body_frame.hpp).
  Eigen::Isometry3d T_body_camera = opticalToBody();
  // runtime
  int queue_capacity = 4;        ///< frames buffered between capture and VO; full: drop the oldest
  bool realtime = false;         ///< pace replay at the recorded rate
  // lcm
  std::string lcm_url;           ///< "" = no LCM publishing
  std::string pose_channel = "RGBDVO_POSE";
  std::string odometry_channel = "RGBDVO_ODOMETRY";
  std::string tuning_channel = "RGBDVO_TUNING";
  std::string info_channel = "RGBDVO_INFO";
  bool lcm_host_utime = false;   ///< `lcm.host_utime`: stamp LCM messages with the host clock at receipt (LcmPublisher::setHostUtime)
  // on-line tuner; keys under `online_tuner:`
  bool online_enabled = false;
  /// Every numeric setting of the on-line tuner (config/online_settings.hpp, one table row
  /// each). The loader sets min_window and restore_frames, when the file leaves them out, to
  /// min(their default, window).
  OnlineTunerSettings online;
  std::string online_knob = "none";    ///< second AKAZE knob: none | sublevels | diffusivity | octaves
  std::string online_fitness = "self"; ///< self (self-supervised) | rpe (needs ground truth)
  double online_target_survivors = 250;  ///< survivors a frame should keep (fitness shortfall term)
  /// Pin the tuner's threads: "auto" = the last CPU when opencv_threads is 1 and there are >= 2
  /// CPUs (the VO then keeps the others), "none", or a CPU number.
  std::string online_cpu = "auto";
  int online_opencv_threads = 0;       ///< OpenCV threads of the process with the tuner on (0 = OpenCV's default; 1 = the tuner gets a core)
};

/// Throws ConfigError. Relative paths inside the file resolve against the file's folder.
RunConfig loadRunConfig(const std::string& path);

/// Directory of the shipped config files: $RGBDVO_CONFIG_DIR, else an install's
/// <exe>/../share/rgbdvo/config, else config/ in the source tree this was built from.
std::string configDir();

}  // namespace rgbdvo
