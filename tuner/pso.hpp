/// Canonical particle swarm optimisation as in Kostusiak & Skrzypczynski (2019), sec. 3.2,
/// after Eberhart & Kennedy (1995):
///
///   v <- w v + c1 r1 (l_best - p) + c2 r2 (g_best - p),   |v_d| <= v_max,   p <- p + v
///
/// with c1 = c2 = 2 and w = 1 (the paper's "most simple variant": no inertia weight), r1, r2
/// drawn uniformly in [0, 1) per particle and per dimension, velocities initialised uniformly in
/// [-v_init, v_init] ("random values close to zero", after Engelbrecht 2012), 40 particles, at
/// most 20 iterations, synchronous update (the whole swarm moves, then is evaluated as one
/// batch on the pool; g_best is updated after the batch). Positions that leave [0, 1] are put
/// back on the wall and that velocity component is zeroed.
///
/// The velocity clamp. The paper clamps velocities to +-0.005 in parameter units. Its five
/// parameters have very different ranges, so that clamp means different things per dimension:
/// with this project's box (core/params.cpp) it is 2.5 % of the d_E range (0.001..0.2 m), 0.53 %
/// of the Gamma_o range (0.05..0.99) and half the whole tau_A range (1e-5..0.01). A particle
/// could then move Gamma_o by at most 0.1 in 20 iterations, i.e. the swarm barely leaves its
/// initial positions in that dimension, while tau_A jumps across its box in one step. In
/// normalised coordinates we use one clamp for all dimensions instead: v_max = 0.1 (10 % of
/// each box side per iteration, so a particle can cross the box in half the iteration limit).
/// `paperVelocityClamp()` gives the literal per-dimension mapping 0.005 / (hi - lo) (linear
/// dimensions; for a log-scaled dimension, the log10 span of [lo, lo + 0.005] over the box's
/// log10 span, capped at 1) for anyone who wants to reproduce the paper's clamp instead.
#pragma once

#include "rgbdvo/tuner/optimizer.hpp"
#include "rgbdvo/tuner/search_space.hpp"

namespace rgbdvo {

struct PsoOptions {
  CommonOptions common;
  int particles = 40;
  double c1 = 2.0, c2 = 2.0;
  double inertia = 1.0;        ///< w; 1 = canonical (the paper)
  double v_max = 0.1;          ///< clamp per dimension, normalised units (see the header comment)
  std::vector<double> v_max_per_dim;  ///< overrides v_max when not empty (size = dims)
  double v_init = 0.01;        ///< initial velocities uniform in [-v_init, v_init], normalised units
};

/// Minimises `objective` over [0, 1]^dims. Throws std::invalid_argument for bad options.
OptimResult optimizePso(int dims, BatchObjective& objective, const PsoOptions& opt);

/// The paper's +-0.005 (parameter units) expressed per dimension in normalised units.
std::vector<double> paperVelocityClamp(const SearchSpace& space, double clamp = 0.005);

}  // namespace rgbdvo
