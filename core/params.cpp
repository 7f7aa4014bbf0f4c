#include "core/params.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

const std::vector<ParamSpec>& paramTable() {
  static const std::vector<ParamSpec> k{
      {"d_e1_m", "m", 0.001, 0.2, &VoParams::d_e1_m, "RANSAC loop 1 initial inlier distance", false},
      {"gamma_o1", "ratio", 0.05, 0.99, &VoParams::gamma_o1, "RANSAC loop 1 required inliers / all matches", false},
      {"d_e2_m", "m", 0.001, 0.2, &VoParams::d_e2_m, "RANSAC loop 2 initial inlier distance", false},
      {"gamma_o2", "ratio", 0.05, 0.99, &VoParams::gamma_o2, "RANSAC loop 2 required inliers / loop-1 survivors", false},
      {"tau_a", "", 1e-5, 0.01, &VoParams::tau_a, "AKAZE detector response threshold (keyframe default 0.00115; the paper's method 0.002)", true},
      {"akaze_octaves", "", 1, 8, &VoParams::akaze_octaves, "AKAZE scale-space octaves", false},
      {"akaze_sublevels", "", 1, 8, &VoParams::akaze_sublevels, "AKAZE sublevels per octave (keyframe default 1; the paper's method 4)", false},
      {"akaze_diffusivity", "", 0, 3, &VoParams::akaze_diffusivity, "AKAZE diffusivity: 0 PM_G1, 1 PM_G2, 2 WEICKERT, 3 CHARBONNIER", false},
      {"akaze_decimate", "", 1, 4, &VoParams::akaze_decimate, "AKAZE on the image shrunk by this factor, keypoints mapped back to full resolution (1 = full size)", false},
      {"detect_floor_tau", "", 0.0, 0.01, &VoParams::detect_floor_tau, "detect at this lower AKAZE threshold and select by response (0 = off; the on-line tuner's cache)", false},
      {"min_depth_m", "m", 0.0, 10.0, &VoParams::min_depth_m, "nearer depth is invalid", false},
      {"max_depth_m", "m", 0.1, 20.0, &VoParams::max_depth_m, "farther depth is invalid", false},
      {"max_depth_step_m", "m", 0.001, 5.0, &VoParams::max_depth_step_m, "max depth span in a keypoint's 3x3 neighbourhood", false},
      {"max_hamming", "bits", 1, 486, &VoParams::max_hamming, "max descriptor distance of a match", false},
      {"ransac_draws", "", 1, 100000, &VoParams::ransac_draws, "3-pair draws before d_E is raised", false},
      {"ransac_growth", "", 1.01, 10.0, &VoParams::ransac_growth, "factor applied to d_E on a raise", false},
      {"ransac_max_raises", "", 0, 100, &VoParams::ransac_max_raises, "raises before the frame fails", false},
      {"min_inliers", "", 3, 10000, &VoParams::min_inliers, "pairs needed after each loop", false},
      {"max_failed_streak", "", 0, 1000, &VoParams::max_failed_streak, "failed frames in a row before the reference resets", false},
      {"seed", "", 0, 1.8e19, &VoParams::seed, "RNG seed", false},
      {"method", "", 0, 1, &VoParams::method, "odometry: paper (0, the paper's frame-to-frame two-loop RANSAC) or keyframe (1)", false},
      {"kf_min_inliers", "", 6, 5000, &VoParams::kf_min_inliers, "keyframe method: fewer refined inliers make the frame the new keyframe", false},
      {"kf_min_fraction", "ratio", 0.0, 1.0, &VoParams::kf_min_fraction, "keyframe method: the bound above is at most this fraction of the keyframe's keypoints with depth (0 = off)", false},
      {"msac_iterations", "", 1, 100000, &VoParams::msac_iterations, "keyframe method: most MSAC hypotheses per frame", false},
      {"msac_threshold", "sigma", 0.5, 20.0, &VoParams::msac_threshold, "keyframe method: MSAC inlier bound on the noise-normalised error", false},
      {"refine_iterations", "", 0, 100, &VoParams::refine_iterations, "keyframe method: Gauss-Newton iterations of the refinement (0 = Kabsch)", false},
      {"refine_gate", "sigma", 0.5, 20.0, &VoParams::refine_gate, "keyframe method: Mahalanobis gate after the first refinement", false},
      {"depth_noise_k", "1/m", 0.0, 0.1, &VoParams::depth_noise_k, "keyframe method: axial depth noise sigma_z = k z^2", false},
      {"pixel_noise_px", "px", 0.05, 20.0, &VoParams::pixel_noise_px, "keyframe method: keypoint localisation noise at the finest scale", false},
      {"cov_scale", "", 1e-3, 1e6, &VoParams::cov_scale, "keyframe method: factor on the reported covariance (400: calibrated on TUM fr1_xyz; the renderer wants ~0.16)", true},
      {"motion_prior", "", 0, 1, &VoParams::motion_prior, "keyframe method: 1 = constant-velocity prior (hypothesis + bridge over failed frames)", false},
      {"depth_sync", "", 0, 1, &VoParams::depth_sync, "keyframe method: 1 = move keypoint depth to the colour image's capture time (unsynchronised streams)", false},
      {"min_inlier_ratio", "ratio", 0.0, 1.0, &VoParams::min_inlier_ratio, "keyframe method: an estimate whose refined inliers are a smaller fraction of its pairs fails", false},
      {"kf_max_age", "frames", 0, 100000, &VoParams::kf_max_age, "keyframe method with flow: a keyframe this many frames old is replaced (0 = no bound)", false},
      {"keyframe_delay", "frames", 0, 10, &VoParams::keyframe_delay, "keyframe method with flow: a new keyframe is adopted this many frames after it was chosen (its detection can run meanwhile)", false},
      {"max_speed_m_s", "m/s", 0.0, 100.0, &VoParams::max_speed_m_s, "keyframe method: an estimate moving the camera faster fails the frame (0 = no bound)", false},
      {"track_flow", "", 0, 1, &VoParams::track_flow, "keyframe method: 1 = track the keyframe's keypoints by optical flow, detect only for new keyframes; 0 = detect and match every frame", false},
      {"flow_min_inliers", "", 6, 5000, &VoParams::flow_min_inliers, "keyframe method with flow and deferred keyframes: fewer tracked inliers are checked by detecting and matching at once", false},
      {"flow_window_px", "px", 5, 61, &VoParams::flow_window_px, "keyframe method: optical-flow window side", false},
      {"flow_levels", "", 0, 6, &VoParams::flow_levels, "keyframe method: optical-flow pyramid levels above the image", false},
      {"flow_check_px", "px", 0.0, 10.0, &VoParams::flow_check_px, "keyframe method: forward-backward flow check bound (0 = off)", false},
      {"map_keyframes", "", 0, 50, &VoParams::map_keyframes, "keyframe method: earlier keyframes a new keyframe is matched and refined against (0 = off)", false},
      {"map_min_inliers", "", 6, 5000, &VoParams::map_min_inliers, "keyframe method: refined inliers an earlier keyframe needs to anchor a new one", false},
      {"map_max_correction_m", "m", 0.0, 1.0, &VoParams::map_max_correction_m, "keyframe method: largest move of a new keyframe by its anchors", false},
      {"map_adjust_iterations", "", 0, 50, &VoParams::map_adjust_iterations, "keyframe method: Gauss-Newton iterations adjusting the map's keyframe poses with each new keyframe (0 = off)", false},
      {"grey_min_contrast", "grey levels", 0.0, 255.0, &VoParams::grey_min_contrast, "keyframe method: a grey image with a smaller 1-99 percentile spread is scaled up to it before AKAZE and flow (0 = off)", false},
      {"depth_icp", "", 0, 1, &VoParams::depth_icp, "keyframe method: 1 = depth-only ICP estimates a frame the image cannot", false},
      {"max_extrapolation_s", "s", 0.0, 10.0, &VoParams::max_extrapolation_s, "keyframe method: the motion prior extrapolates failed frames for at most this long, then holds", false},
  };
  return k;
}

const char* toString(VoMethod m) {
  switch (m) {
    case VoMethod::kPaper: return "paper";
    case VoMethod::kKeyframe: return "keyframe";
  }
  return "unknown";
}

bool parseMethod(const std::string& name, VoMethod* out) {
  if (name == "paper" || name == "0") *out = VoMethod::kPaper;
  else if (name == "keyframe" || name == "1") *out = VoMethod::kKeyframe;
  else return false;
  return true;
}

const std::vector<std::string>& tunableNames(VoMethod m) {
  static const std::vector<std::string> kf{"tau_a", "msac_threshold", "refine_gate", "kf_min_inliers", "pixel_noise_px"};
  return m == VoMethod::kKeyframe ? kf : thetaNames();
}

const ParamSpec* findParam(const std::string& name) {
  for (const auto& s : paramTable())
    if (name == s.name) return &s;
  return nullptr;
}

double getParam(const VoParams& p, const ParamSpec& s) {
  return std::visit([&](auto m) { return static_cast<double>(p.*m); }, s.field);
}

void setParam(VoParams& p, const ParamSpec& s, double v) {
  std::visit(
      [&](auto m) {
        using T = std::remove_reference_t<decltype(p.*m)>;
        if constexpr (std::is_floating_point_v<T>) p.*m = v;
        else p.*m = static_cast<T>(std::llround(v));
      },
      s.field);
}

std::string validate(const VoParams& p) {
  std::ostringstream os;
  for (const auto& s : paramTable()) {
    const double v = getParam(p, s);
    if (!(v >= s.lo && v <= s.hi)) {
      os << s.name << " = " << v << ": must be in [" << s.lo << ", " << s.hi << "]";
      return os.str();
    }
  }
  if (p.min_depth_m >= p.max_depth_m) {
    os << "min_depth_m = " << p.min_depth_m << ": must be < max_depth_m (" << p.max_depth_m << ")";
    return os.str();
  }
  return {};
}

void selectMethod(VoParams* p, VoMethod m) {
  p->method = static_cast<int>(m);
  if (m != VoMethod::kPaper) return;
  if (p->akaze_sublevels == VoParams{}.akaze_sublevels) p->akaze_sublevels = kPaperAkazeSublevels;
  if (p->tau_a == VoParams{}.tau_a) p->tau_a = kPaperTauA;
}

VoParams namedParams(const std::string& name) {
  VoParams p;  // defaults: the keyframe method, with the paper's manual values in its RANSAC fields
  if (name == "keyframe" || name == "default") return p;
  selectMethod(&p, VoMethod::kPaper);
  if (name == "manual") return p;
  if (name == "op1") {
    p.d_e1_m = 0.059; p.gamma_o1 = 0.812; p.d_e2_m = 0.042; p.gamma_o2 = 0.836; p.tau_a = 0.0021;
    return p;
  }
  if (name == "op2") {
    p.d_e1_m = 0.042; p.gamma_o1 = 0.916; p.d_e2_m = 0.012; p.gamma_o2 = 0.855; p.tau_a = 0.0013;
    return p;
  }
  throw std::invalid_argument("parameter set '" + name + "': unknown, expected keyframe (default), manual, op1, op2 or a YAML file");
}

bool isNamedParams(const std::string& name) {
  return name == "keyframe" || name == "default" || name == "manual" || name == "op1" || name == "op2";
}

std::string toYaml(const VoParams& p) {
  std::ostringstream os;
  os << std::setprecision(10);
  for (const auto& s : paramTable()) {
    if (std::string(s.name) == "method") os << s.name << ": " << toString(p.vo_method()) << "  # ";
    else os << s.name << ": " << getParam(p, s) << "  # ";
    if (*s.unit) os << "[" << s.unit << "] ";
    os << s.doc << "\n";
  }
  return os.str();
}

}  // namespace rgbdvo
