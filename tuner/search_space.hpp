/// The box the tuners search, read from the one parameter table (core/params.hpp).
///
/// Search happens in normalised coordinates x in [0, 1]^n: x = (v - lo) / (hi - lo), or in
/// log10 for parameters flagged log_scale (tau_a). One velocity clamp then fits parameters of
/// very different scales.
#pragma once

#include "rgbdvo/core/params.hpp"

#include <Eigen/Core>
#include <string>
#include <vector>

namespace rgbdvo {

struct SearchDim {
  const ParamSpec* spec = nullptr;
  double lo = 0, hi = 1;  ///< bounds in parameter units (may be narrower than the table's)
  bool log_scale = false;
};

class SearchSpace {
 public:
  /// Dimensions by name, with the table's bounds unless overridden by `lo`/`hi` (same length or empty).
  /// Throws std::invalid_argument for an unknown name.
  explicit SearchSpace(const std::vector<std::string>& names, const std::vector<double>& lo = {},
                       const std::vector<double>& hi = {});
  /// The paper's two strategies: "all" (theta, five dims) and "tau_a".
  static SearchSpace strategy(const std::string& name);

  int dims() const { return static_cast<int>(dims_.size()); }
  const std::vector<SearchDim>& dimensions() const { return dims_; }
  /// Parameter value of normalised coordinate x (clamped to [0, 1]).
  double toValue(int d, double x) const;
  double toUnit(int d, double value) const;
  /// `base` with the searched dimensions set from x.
  VoParams apply(const VoParams& base, const Eigen::VectorXd& x) const;
  Eigen::VectorXd fromParams(const VoParams& p) const;
  /// One line per dimension of `x` lying on a bound of the box (within `tol` of 0 or 1 in
  /// normalised coordinates), e.g. "d_e1_m = 0.001 is on the lower bound of its search box
  /// [0.001, 0.2]: the optimum may lie outside it". A tuned value there was stopped by the box,
  /// not by the objective.
  std::vector<std::string> onBound(const Eigen::VectorXd& x, double tol = 1e-3) const;

 private:
  std::vector<SearchDim> dims_;
};

}  // namespace rgbdvo
