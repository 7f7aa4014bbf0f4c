#include "tuner/tuning.hpp"

#include <stdexcept>

namespace rgbdvo {

SearchSpace tuningSpace(const std::string& strategy, double tau_lo, double tau_hi) {
  if (strategy == "all") {
    std::vector<double> lo, hi;
    for (const auto& n : thetaNames()) {
      const ParamSpec* s = findParam(n);
      lo.push_back(n == "tau_a" ? tau_lo : s->lo);
      hi.push_back(n == "tau_a" ? tau_hi : s->hi);
    }
    return SearchSpace(thetaNames(), lo, hi);
  }
  if (strategy == "tau_a") return SearchSpace({"tau_a"}, {tau_lo}, {tau_hi});
  throw std::invalid_argument("parameters '" + strategy + "': expected all or tau_a");
}

OptimResult runMethod(const std::string& method, int dims, BatchObjective& objective, const CommonOptions& common,
                      int particles) {
  if (method == "pso") {
    PsoOptions o;
    o.common = common;
    o.particles = particles;
    return optimizePso(dims, objective, o);
  }
  if (method == "ea") {
    EaOptions o;
    o.common = common;
    o.max_population = particles;
    o.initial = particles >= 40 ? 10 : std::max(1, particles / 4);
    return optimizeEa(dims, objective, o);
  }
  if (method == "random") {
    RandomSearchOptions o;
    o.common = common;
    o.batch = particles;
    return optimizeRandom(dims, objective, o);
  }
  throw std::invalid_argument("method '" + method + "': expected pso, ea or random");
}

}  // namespace rgbdvo
