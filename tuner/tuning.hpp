/// Glue used by `rgbdvo tune` and the benchmarks: the search box of a strategy and one entry
/// point for the three methods.
#pragma once

#include "rgbdvo/tuner/ecological_ea.hpp"
#include "rgbdvo/tuner/optimizer.hpp"
#include "rgbdvo/tuner/pso.hpp"
#include "rgbdvo/tuner/random_search.hpp"
#include "rgbdvo/tuner/search_space.hpp"

#include <string>

namespace rgbdvo {

/// Default tau_A search box of the tuner: [1e-4, 1e-2] (two decades around the paper's
/// 0.0006-0.0021; below 1e-4 fr1_xyz frames carry ~2000+ keypoints for little gain). The
/// feature cache detects at the lower end.
constexpr double kTuneTauLo = 1e-4;
constexpr double kTuneTauHi = 1e-2;

/// "all" (the parameters that matter to `method`, core's tunableNames: theta for the paper's
/// method, tau_A, msac_threshold, refine_gate, kf_min_inliers, pixel_noise_px for the keyframe
/// method; table bounds, tau_A in [tau_lo, tau_hi]), "tau_a" (tau_A alone, the paper's
/// hierarchical step with the other parameters fixed by the base set), or a comma-separated
/// list of parameter-table names with their table bounds ("all" in the list expands as above),
/// e.g. "all,max_hamming": any parameter the table declares can be searched.
/// Throws std::invalid_argument for an unknown name.
SearchSpace tuningSpace(const std::string& strategy, double tau_lo = kTuneTauLo, double tau_hi = kTuneTauHi,
                        VoMethod method = VoMethod::kPaper);

/// Runs "pso" (particles = swarm size), "ea" (particles = max population; initial = 10, or
/// particles / 4 when fewer than 40) or "random" (particles = batch). Throws std::invalid_argument
/// for another method.
OptimResult runMethod(const std::string& method, int dims, BatchObjective& objective, const CommonOptions& common,
                      int particles = 40);

}  // namespace rgbdvo
