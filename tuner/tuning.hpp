/// Glue used by `rgbdvo tune` and the benchmarks: the search box of a strategy and one entry
/// point for the three methods.
#pragma once

#include "tuner/ecological_ea.hpp"
#include "tuner/optimizer.hpp"
#include "tuner/pso.hpp"
#include "tuner/random_search.hpp"
#include "tuner/search_space.hpp"

#include <string>

namespace rgbdvo {

/// Default tau_A search box of the tuner: [1e-4, 1e-2] (two decades around the paper's
/// 0.0006-0.0021; below 1e-4 fr1_xyz frames carry ~2000+ keypoints for little gain). The
/// feature cache detects at the lower end.
constexpr double kTuneTauLo = 1e-4;
constexpr double kTuneTauHi = 1e-2;

/// "all" (the five theta dims, table bounds, tau_A in [tau_lo, tau_hi]) or "tau_a" (tau_A
/// alone, the paper's hierarchical step with the RANSAC parameters fixed by the base set).
/// Throws std::invalid_argument for another name.
SearchSpace tuningSpace(const std::string& strategy, double tau_lo = kTuneTauLo, double tau_hi = kTuneTauHi);

/// Runs "pso" (particles = swarm size), "ea" (particles = max population; initial = 10, or
/// particles / 4 when fewer than 40) or "random" (particles = batch). Throws std::invalid_argument
/// for another method.
OptimResult runMethod(const std::string& method, int dims, BatchObjective& objective, const CommonOptions& common,
                      int particles = 40);

}  // namespace rgbdvo
