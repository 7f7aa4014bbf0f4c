/// Random search: the baseline with the optimizers' interface. Each iteration evaluates
/// `batch` points drawn uniformly in [0, 1]^n (the seeds first), as one batch on the pool;
/// the same stop rules as PSO and the EA.
#pragma once

#include "rgbdvo/tuner/optimizer.hpp"

namespace rgbdvo {

struct RandomSearchOptions {
  CommonOptions common;
  int batch = 40;  ///< points per iteration (as many as PSO has particles)
};

OptimResult optimizeRandom(int dims, BatchObjective& objective, const RandomSearchOptions& opt);

}  // namespace rgbdvo
