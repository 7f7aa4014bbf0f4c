#include "tuner/tuning.hpp"

#include <sstream>
#include <stdexcept>

namespace rgbdvo {

SearchSpace tuningSpace(const std::string& strategy, double tau_lo, double tau_hi, VoMethod method) {
  if (strategy == "tau_a") return SearchSpace({"tau_a"}, {tau_lo}, {tau_hi});
  // "all" = the method's tunable parameters; otherwise a comma-separated list of table names.
  std::vector<std::string> names;
  std::stringstream ss(strategy);
  for (std::string item; std::getline(ss, item, ',');) {
    if (item == "all") {
      names.insert(names.end(), tunableNames(method).begin(), tunableNames(method).end());
    } else if (findParam(item) && item != "seed") {
      names.push_back(item);
    } else {
      std::string known;
      for (const auto& p : paramTable())
        if (std::string(p.name) != "seed") known += std::string(known.empty() ? "" : ", ") + p.name;
      throw std::invalid_argument("parameters '" + strategy + "': '" + item +
                                  "' is not a parameter (expected all, tau_a or a comma-separated list of: " + known + ")");
    }
  }
  if (names.empty()) throw std::invalid_argument("parameters '" + strategy + "': expected all, tau_a or a list of parameters");
  std::vector<double> lo, hi;
  for (size_t i = 0; i < names.size(); ++i) {
    for (size_t j = 0; j < i; ++j)
      if (names[j] == names[i]) throw std::invalid_argument("parameters '" + strategy + "': " + names[i] + " given twice");
    const ParamSpec* s = findParam(names[i]);
    lo.push_back(names[i] == "tau_a" ? tau_lo : s->lo);
    hi.push_back(names[i] == "tau_a" ? tau_hi : s->hi);
  }
  return SearchSpace(names, lo, hi);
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
