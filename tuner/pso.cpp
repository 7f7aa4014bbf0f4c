#include "tuner/pso.hpp"

#include <cmath>
#include <stdexcept>

namespace rgbdvo {

std::vector<double> paperVelocityClamp(const SearchSpace& space, double clamp) {
  std::vector<double> v;
  for (const auto& d : space.dimensions()) {
    if (d.log_scale) {
      const double span = std::log10(d.hi) - std::log10(d.lo);
      v.push_back(std::min(1.0, (std::log10(d.lo + clamp) - std::log10(d.lo)) / span));
    } else {
      v.push_back(std::min(1.0, clamp / (d.hi - d.lo)));
    }
  }
  return v;
}

OptimResult optimizePso(int dims, BatchObjective& objective, const PsoOptions& opt) {
  if (opt.particles < 1) throw std::invalid_argument("pso: particles = " + std::to_string(opt.particles) + ": must be >= 1");
  if (!opt.v_max_per_dim.empty() && static_cast<int>(opt.v_max_per_dim.size()) != dims)
    throw std::invalid_argument("pso: v_max_per_dim has " + std::to_string(opt.v_max_per_dim.size()) +
                                " entries, expected " + std::to_string(dims));
  if (!(opt.v_max > 0)) throw std::invalid_argument("pso: v_max must be > 0");
  if (static_cast<int>(opt.common.seeds.size()) > opt.particles)
    throw std::invalid_argument("pso: " + std::to_string(opt.common.seeds.size()) + " seeds for " +
                                std::to_string(opt.particles) + " particles");
  Eigen::VectorXd vmax(dims);
  for (int d = 0; d < dims; ++d) vmax[d] = opt.v_max_per_dim.empty() ? opt.v_max : opt.v_max_per_dim[d];

  RunTracker tracker(opt.common, dims);
  std::mt19937_64 rng(opt.common.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const int m = opt.particles;

  std::vector<Evaluation> first = initialBatch(dims, m, opt.common.seeds, rng, objective, tracker);
  std::vector<Eigen::VectorXd> pos(m), vel(m), lbest(m);
  std::vector<double> lbest_f(m, kInf);
  for (int i = 0; i < m; ++i) {
    pos[i] = first[i].x;
    vel[i].resize(dims);
    for (int d = 0; d < dims; ++d) vel[i][d] = (2.0 * u01(rng) - 1.0) * opt.v_init;
    lbest[i] = pos[i];
    if (first[i].evaluated || first[i].reused) lbest_f[i] = first[i].fitness;
  }
  tracker.notePopulation(m);
  if (auto stop = tracker.endIteration(0, pos)) return tracker.finish(*stop);

  for (int it = 1;; ++it) {
    // g_best is the best evaluated so far (ties: the earliest).
    const Eigen::VectorXd g = tracker.bestX();
    const bool have_g = std::isfinite(tracker.best());
    for (int i = 0; i < m; ++i) {
      for (int d = 0; d < dims; ++d) {
        const double r1 = u01(rng), r2 = u01(rng);
        double v = opt.inertia * vel[i][d] + opt.c1 * r1 * (lbest[i][d] - pos[i][d]);
        if (have_g) v += opt.c2 * r2 * (g[d] - pos[i][d]);
        v = std::clamp(v, -vmax[d], vmax[d]);
        double p = pos[i][d] + v;
        if (p < 0.0 || p > 1.0) {
          p = std::clamp(p, 0.0, 1.0);
          v = 0.0;
        }
        vel[i][d] = v;
        pos[i][d] = p;
      }
    }
    const int allowed = tracker.allowance(m);
    std::vector<Eigen::VectorXd> xs(pos.begin(), pos.begin() + allowed);
    std::vector<Evaluation> batch = objective.evaluate(xs, tracker.deadline());
    for (int i = 0; i < allowed; ++i) {
      batch[i].iteration = it;
      batch[i].index = i;
      if (batch[i].evaluated && batch[i].fitness < lbest_f[i]) {
        lbest_f[i] = batch[i].fitness;
        lbest[i] = pos[i];
      }
    }
    tracker.record(batch);
    if (auto stop = tracker.endIteration(it, pos)) return tracker.finish(*stop);
  }
}

}  // namespace rgbdvo
