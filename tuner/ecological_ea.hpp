/// The ecology-inspired evolutionary algorithm of Annunziato & Pizzuti (2000) as Kostusiak &
/// Skrzypczynski (2019, sec. 3.3) use it, with real-valued genomes in [0, 1]^n.
///
/// Start: `initial` random individuals (10; seeds first), all evaluated. Each generation i
/// walks over the individuals alive at its start, in order, skipping any that died earlier in
/// the same generation, with P_i = population size at the start of generation i / max_population:
///  - with probability 1 - P_i the individual mutates: a child that is a copy of it with one
///    gene (chosen uniformly) changed by a normal step N(0, mutation_sigma), clamped to [0, 1];
///    the parent stays;
///  - otherwise it interacts with a partner drawn uniformly among the other living
///    individuals (if there is none it mutates instead): with probability P_i they fight (the one with the worse fitness dies; ties:
///    the partner dies), otherwise they reproduce by single-point crossover.
/// Crossover point. The point c is drawn from N(n/2, crossover_sigma * n), clamped to [0, n],
/// and read as a real position along the genome: genes wholly left of c come from the first
/// parent, wholly right from the second, and the gene that c falls into is the blend
/// a + f (b - a) with f the fraction of that gene lying right of c. For n >= 2 and an integer c
/// this is ordinary single-point crossover; the blend makes it meaningful for the tau_A-only
/// strategy (n = 1), where a whole-gene crossover could only clone a parent. One child per mating.
/// The children of a generation are evaluated as one batch on the pool, then inserted in the
/// order they were made; an insertion into a full population first removes the weakest
/// individual of population + child (the child itself if it is no better than the weakest;
/// among equally weak members of the population, the oldest).
/// So the population never exceeds max_population. Stop rules are PSO's (target, stall,
/// iteration limit, budgets). A generation without children (all fights) still counts as an
/// iteration. The evaluation budget caps the children of the last generation (the first ones
/// made are kept).
#pragma once

#include "rgbdvo/tuner/optimizer.hpp"

namespace rgbdvo {

struct EaOptions {
  CommonOptions common;
  int initial = 10;          ///< first generation (the paper: 10)
  int max_population = 40;   ///< r (the paper: 40)
  double mutation_sigma = 0.1;   ///< normalised units
  double crossover_sigma = 0.25; ///< sd of the crossover point as a fraction of the genome length
};

/// Minimises `objective` over [0, 1]^dims. Throws std::invalid_argument for bad options.
/// OptimResult::max_population is the largest population held at any time.
OptimResult optimizeEa(int dims, BatchObjective& objective, const EaOptions& opt);

/// The crossover of two genomes at real point c in [0, n] (see the header comment). Exposed for tests.
Eigen::VectorXd crossoverAt(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double c);

}  // namespace rgbdvo
