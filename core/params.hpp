/// Parameters of the odometry, declared once in a table (name, unit, bounds, default, doc).
///
/// The table drives YAML loading (config/), printing, validation and the tuner's search box.
/// theta = (d_E1, Gamma_o1, d_E2, Gamma_o2, tau_A) are the five the paper tunes; the rest have
/// defaults that are rarely changed.
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace rgbdvo {

/// Which odometry runs. kPaper is the paper's frame-to-frame two-loop RANSAC, unchanged;
/// kKeyframe tracks against a keyframe with MSAC, a constant-velocity prior and a
/// noise-weighted refinement (core/odometry.hpp says how).
enum class VoMethod : int { kPaper = 0, kKeyframe = 1 };
const char* toString(VoMethod m);
/// "paper" or "keyframe" (also "0" / "1"); false when the name is unknown.
bool parseMethod(const std::string& name, VoMethod* out);

struct VoParams {
  /// The method; stored as an int so the parameter table can hold it (0 paper, 1 keyframe).
  int method = static_cast<int>(VoMethod::kKeyframe);
  // --- theta: the paper's five (Kostusiak & Skrzypczynski 2019, Table 2, "manual" defaults) ---
  double d_e1_m = 0.03;     ///< RANSAC loop 1 initial inlier distance, metres
  double gamma_o1 = 0.80;   ///< RANSAC loop 1 required inlier ratio (inliers / all pairs), 0..1
  double d_e2_m = 0.003;    ///< RANSAC loop 2 initial inlier distance, metres
  double gamma_o2 = 0.80;   ///< RANSAC loop 2 required inlier ratio (inliers / loop-1 survivors)
  /// AKAZE detector response threshold (OpenCV `threshold`). The keyframe method's default,
  /// 0.00115, goes with its one sublevel per octave; the paper's method uses 0.002 (its named
  /// sets, and selectMethod() when this is left at the keyframe default).
  double tau_a = 0.00115;

  // --- AKAZE ---
  int akaze_octaves = 4;          ///< scale-space octaves
  /// Sublevels per octave. The keyframe method's default is 1 (with tau_a 0.00115: a scale space
  /// at about a third of the paper's cost, and the keyframe's AKAZE within half a frame interval
  /// on the second core); the paper's method uses 4, OpenCV's default (its named sets, and
  /// selectMethod() when this is left at 1).
  int akaze_sublevels = 1;
  int akaze_diffusivity = 1;      ///< 0 PM_G1, 1 PM_G2, 2 WEICKERT, 3 CHARBONNIER (OpenCV enum)
  /// AKAZE runs on the grey image shrunk by this factor (area average); keypoints come back in
  /// full-resolution pixels, sizes scaled, depth looked up at full resolution. 1 = full size.
  int akaze_decimate = 1;
  /// When > 0 and below tau_a: detect at this threshold and keep the keypoints whose response
  /// passes tau_a (same result up to AKAZE's non-maximum suppression). The full set is kept as
  /// Odometry::lastDetection() so an on-line tuner can try lower thresholds without detecting again.
  double detect_floor_tau = 0;

  // --- depth validity ---
  double min_depth_m = 0.4;       ///< nearer depth is treated as invalid, metres
  double max_depth_m = 4.5;       ///< farther depth is treated as invalid, metres
  double max_depth_step_m = 0.05; ///< reject a keypoint whose 3x3 depth neighbourhood spans more (discontinuity), metres

  // --- matching ---
  int max_hamming = 120;          ///< reject cross-checked matches with a larger descriptor distance, bits (of 486)

  // --- RANSAC ---
  int ransac_draws = 100;         ///< draws of 3 pairs before the threshold is raised
  double ransac_growth = 1.5;     ///< factor applied to d_E after `ransac_draws` failed draws
  int ransac_max_raises = 12;     ///< give up (status RANSAC_FAILED) after this many raises
  int min_inliers = 6;            ///< fewer pairs after either loop fails the frame
  int max_failed_streak = 3;      ///< after this many failed frames in a row the reference is reset

  // --- keyframe method (method: keyframe) ---
  int kf_min_inliers = 150;       ///< a frame whose refined inliers fall below this becomes the new keyframe
  /// When > 0, the bound is at most this fraction of the keyframe's own keypoints with depth: a
  /// keyframe with few keypoints (motion blur) is kept while it tracks most of them.
  double kf_min_fraction = 0;
  int msac_iterations = 300;      ///< at most this many 3-pair hypotheses (fewer when the adaptive bound is met)
  double msac_threshold = 5.0;    ///< MSAC inlier bound on the noise-normalised 3-D error, sigmas
  int refine_iterations = 10;     ///< Gauss-Newton iterations of the noise-weighted refinement (0 = Kabsch only)
  double refine_gate = 3.0;       ///< drop pairs whose Mahalanobis error exceeds this after a first refinement, sigmas
  double depth_noise_k = 0.004;   ///< axial depth noise sigma_z = k z^2, 1/m (Kinect's own is ~1.4e-3; larger absorbs registration error)
  double pixel_noise_px = 0.5;    ///< keypoint localisation noise at the finest scale, pixels
  /// Factor on the reported covariance (FrameResult::cov_ref_cur) of a tracked frame; the
  /// estimate itself does not use it. The noise model above spreads per-keypoint errors that
  /// average down with the inlier count; a real sensor's systematic errors (depth registration,
  /// rolling shutter, stream offsets) do not. 400: mean NEES 6 on TUM fr1_xyz (Kinect v1),
  /// checked on fr1_rpy (5.5); the renderer's noise matches the model and wants ~0.16
  /// (docs/measurements/2026-12-20-covariance.md, tools/bench/bench_cov.cpp).
  double cov_scale = 400.0;
  int motion_prior = 1;           ///< 1: constant-velocity prediction scored as a hypothesis and carried through failed frames
  /// 1: move each keypoint's depth from the depth image's capture time to the colour image's
  /// (the keypoint's pixel is the colour image's) with the constant-velocity motion; matters
  /// where the streams are not synchronised (Kinect v1 / TUM fr1: offsets of +-15 ms).
  int depth_sync = 1;
  /// An estimate fails when its refined inliers are fewer than this fraction of its pairs
  /// (matches or tracks): few pairs agreeing on a motion is a blank or textureless view, not motion.
  double min_inlier_ratio = 0.1;
  /// An estimate that moves the camera faster than this since the last frame fails the frame
  /// (a degenerate fit, not motion); 0 = no bound. A hand-held Kinect moves at most ~2 m/s.
  double max_speed_m_s = 4.0;
  /// 1: between keyframes, the keyframe's keypoints are tracked into each frame by pyramidal
  /// Lucas-Kanade (seeded by the motion prior) instead of detecting and matching AKAZE; AKAZE runs
  /// only when a frame becomes a keyframe (or tracking fails). 0: detect and match every frame.
  int track_flow = 1;
  /// With track_flow: a frame chosen as keyframe is adopted this many frames later, so that its
  /// AKAZE detection can run beside tracking (the runtime does it on the other core); 0 = detect
  /// and adopt at once, on the tracking path.
  int keyframe_delay = 1;
  /// With track_flow: a keyframe is replaced once it is this many frames old (0 = only when the
  /// inliers run short): flow follows the keyframe's patches, which warp as the view changes.
  int kf_max_age = 10;
  /// With track_flow and keyframe_delay > 0: a tracked estimate with fewer refined inliers than
  /// this is checked against detecting and matching the frame at once (on the tracking path);
  /// between this and kf_min_inliers the tracked estimate stands and the frame becomes the next
  /// (deferred) keyframe. At kf_min_inliers or above it, every short track is checked.
  int flow_min_inliers = 40;
  int flow_window_px = 21;        ///< Lucas-Kanade window side, pixels
  int flow_levels = 3;            ///< pyramid levels above the full image
  double flow_check_px = 0.5;     ///< drop tracks whose backward flow misses the keyframe pixel by more (0 = no check), pixels
  /// Local map: a new keyframe is matched against up to this many earlier keyframes and its pose
  /// refined against all their points at once (0 = its predecessor's estimate only). Drift then
  /// grows per view left behind, not per keyframe.
  int map_keyframes = 10;
  int map_min_inliers = 50;       ///< an earlier keyframe anchors the new one with at least this many refined inliers
  /// An anchor (or the joint refinement) that moves the new keyframe further from its tracked
  /// pose than this is refused (a false match on repeated texture, not drift), metres.
  double map_max_correction_m = 0.05;
  /// Gauss-Newton iterations of the window adjustment: at each new keyframe, the poses of the
  /// map's keyframes (all but the oldest) and the new one's, over every anchoring link among
  /// them (0 = off: only the new keyframe moves).
  int map_adjust_iterations = 0;
  /// Brightness-robust detection: a grey image whose contrast (the spread between its 1st and
  /// 99th intensity percentiles) is below this is scaled up to it before AKAZE and optical flow,
  /// so that a dimmed view keeps its keypoints (AKAZE's threshold is an absolute response, which
  /// falls with the square of the image's gain). 0 = off. Views at or above it are untouched.
  double grey_min_contrast = 100;
  /// 1: when the image gives no motion, a projective point-to-plane ICP of the depth image against
  /// the last tracked frame's (core/depth_icp.hpp) estimates it; directions the depth leaves
  /// unconstrained keep the motion prior's value. 0 = off.
  int depth_icp = 1;
  /// The motion prior extrapolates a failed frame's pose at constant velocity for at most this
  /// long after the last tracked frame, then holds it, seconds.
  double max_extrapolation_s = 0.5;

  uint64_t seed = 1;              ///< RNG seed; a frame's draws use hash(seed, frame seq)

  VoMethod vo_method() const { return static_cast<VoMethod>(method); }
};

/// The five parameters the paper optimises, in its order (d_E1, Gamma_o1, d_E2, Gamma_o2, tau_A).
inline const std::vector<std::string>& thetaNames() {
  static const std::vector<std::string> k{"d_e1_m", "gamma_o1", "d_e2_m", "gamma_o2", "tau_a"};
  return k;
}

/// The parameters a tuner searches for a method ("all" in `rgbdvo tune --params`): the paper's
/// theta for kPaper; for kKeyframe the five that matter to it (the paper's RANSAC four are unused
/// there): tau_a, msac_threshold, refine_gate, kf_min_inliers, pixel_noise_px.
const std::vector<std::string>& tunableNames(VoMethod m);

/// One row of the parameter table.
struct ParamSpec {
  const char* name;   ///< YAML key and CLI name
  const char* unit;   ///< "m", "ratio", "bits", ... ("" if dimensionless)
  double lo, hi;      ///< valid (and search) bounds, inclusive
  std::variant<double VoParams::*, int VoParams::*, uint64_t VoParams::*> field;
  const char* doc;
  bool log_scale;     ///< search in log10 space (tau_a spans decades)
};

/// The table. Order: theta first (paper order), then the rest.
const std::vector<ParamSpec>& paramTable();
/// Row by name, or nullptr.
const ParamSpec* findParam(const std::string& name);

double getParam(const VoParams& p, const ParamSpec& s);
/// Sets the value (rounded for integer fields). Does not validate.
void setParam(VoParams& p, const ParamSpec& s, double v);

/// Empty when every field is inside its bounds and the cross-field rules hold, otherwise one
/// message naming the field, its value and the rule ("gamma_o1 = 1.3: must be in [0, 1]").
std::string validate(const VoParams& p);

/// The paper's AKAZE: OpenCV's default 4 sublevels per octave, threshold 0.002 (Table 2, manual).
constexpr int kPaperAkazeSublevels = 4;
constexpr double kPaperTauA = 0.002;
/// Sets the method. Switching to the paper's method also gives it the paper's AKAZE sublevels
/// and threshold where they are at the keyframe method's defaults (a value set otherwise is kept).
void selectMethod(VoParams* p, VoMethod m);

/// The paper's Table 2 sets: "manual", "op1" (tuned on fr1_desk), "op2" (tuned on fr1_room),
/// all with method paper; "keyframe" (also "default"): the keyframe method's defaults.
/// Throws std::invalid_argument for any other name.
VoParams namedParams(const std::string& name);
/// True for the names namedParams knows.
bool isNamedParams(const std::string& name);

/// Multi-line "name: value  # unit, doc" listing, valid YAML.
std::string toYaml(const VoParams& p);

}  // namespace rgbdvo
