#include "tuner/search_space.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

SearchSpace::SearchSpace(const std::vector<std::string>& names, const std::vector<double>& lo,
                         const std::vector<double>& hi) {
  for (size_t i = 0; i < names.size(); ++i) {
    const ParamSpec* s = findParam(names[i]);
    if (!s) throw std::invalid_argument("search space: unknown parameter '" + names[i] + "'");
    SearchDim d;
    d.spec = s;
    d.lo = lo.empty() ? s->lo : lo.at(i);
    d.hi = hi.empty() ? s->hi : hi.at(i);
    d.log_scale = s->log_scale;
    if (!(d.lo < d.hi)) throw std::invalid_argument("search space: " + names[i] + " has lo >= hi");
    if (d.log_scale && d.lo <= 0) throw std::invalid_argument("search space: " + names[i] + " is log-scaled and needs lo > 0");
    dims_.push_back(d);
  }
}

SearchSpace SearchSpace::strategy(const std::string& name) {
  if (name == "all") return SearchSpace(thetaNames());
  if (name == "tau_a") return SearchSpace({"tau_a"});
  throw std::invalid_argument("search strategy '" + name + "': expected all or tau_a");
}

double SearchSpace::toValue(int i, double x) const {
  const SearchDim& d = dims_.at(i);
  x = std::clamp(x, 0.0, 1.0);
  if (d.log_scale) return std::pow(10.0, std::log10(d.lo) + x * (std::log10(d.hi) - std::log10(d.lo)));
  return d.lo + x * (d.hi - d.lo);
}

double SearchSpace::toUnit(int i, double v) const {
  const SearchDim& d = dims_.at(i);
  double x = d.log_scale ? (std::log10(std::max(v, d.lo)) - std::log10(d.lo)) / (std::log10(d.hi) - std::log10(d.lo))
                         : (v - d.lo) / (d.hi - d.lo);
  return std::clamp(x, 0.0, 1.0);
}

VoParams SearchSpace::apply(const VoParams& base, const Eigen::VectorXd& x) const {
  VoParams p = base;
  for (int i = 0; i < dims(); ++i) setParam(p, *dims_[i].spec, toValue(i, x[i]));
  return p;
}

std::vector<std::string> SearchSpace::onBound(const Eigen::VectorXd& x, double tol) const {
  std::vector<std::string> out;
  for (int i = 0; i < dims() && i < x.size(); ++i) {
    const bool low = x[i] <= tol, high = x[i] >= 1.0 - tol;
    if (!low && !high) continue;
    const SearchDim& d = dims_[i];
    std::ostringstream os;
    os << std::setprecision(6) << d.spec->name << " = " << toValue(i, x[i]) << " is on the " << (low ? "lower" : "upper")
       << " bound of its search box [" << d.lo << ", " << d.hi << "]: the optimum may lie outside it";
    out.push_back(os.str());
  }
  return out;
}

Eigen::VectorXd SearchSpace::fromParams(const VoParams& p) const {
  Eigen::VectorXd x(dims());
  for (int i = 0; i < dims(); ++i) x[i] = toUnit(i, getParam(p, *dims_[i].spec));
  return x;
}

}  // namespace rgbdvo
