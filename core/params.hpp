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

struct VoParams {
  // --- theta: the paper's five (Kostusiak & Skrzypczynski 2019, Table 2, "manual" defaults) ---
  double d_e1_m = 0.03;     ///< RANSAC loop 1 initial inlier distance, metres
  double gamma_o1 = 0.80;   ///< RANSAC loop 1 required inlier ratio (inliers / all pairs), 0..1
  double d_e2_m = 0.003;    ///< RANSAC loop 2 initial inlier distance, metres
  double gamma_o2 = 0.80;   ///< RANSAC loop 2 required inlier ratio (inliers / loop-1 survivors)
  double tau_a = 0.002;     ///< AKAZE detector response threshold (OpenCV `threshold`)

  // --- AKAZE ---
  int akaze_octaves = 4;          ///< scale-space octaves
  int akaze_sublevels = 4;        ///< sublevels per octave
  int akaze_diffusivity = 1;      ///< 0 PM_G1, 1 PM_G2, 2 WEICKERT, 3 CHARBONNIER (OpenCV enum)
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

  uint64_t seed = 1;              ///< RNG seed; a frame's draws use hash(seed, frame seq)
};

/// The five parameters the paper optimises, in its order (d_E1, Gamma_o1, d_E2, Gamma_o2, tau_A).
inline const std::vector<std::string>& thetaNames() {
  static const std::vector<std::string> k{"d_e1_m", "gamma_o1", "d_e2_m", "gamma_o2", "tau_a"};
  return k;
}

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

/// The paper's Table 2 sets: "manual", "op1" (tuned on fr1_desk), "op2" (tuned on fr1_room).
/// Throws std::invalid_argument for any other name.
VoParams namedParams(const std::string& name);

/// Multi-line "name: value  # unit, doc" listing, valid YAML.
std::string toYaml(const VoParams& p);

}  // namespace rgbdvo
