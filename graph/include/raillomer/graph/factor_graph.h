#pragma once
// A factor graph: a list of factors over keys in a Values container, solved with Ceres.
#include <vector>

#include "raillomer/graph/factor.h"
#include "raillomer/graph/solver_options.h"
#include "raillomer/graph/values.h"

namespace raillomer {

class FactorGraph {
 public:
  void add(FactorPtr factor);
  const std::vector<FactorPtr>& factors() const { return factors_; }
  std::vector<FactorPtr>& factors() { return factors_; }
  size_t size() const { return factors_.size(); }

  // 1/2 sum rho(|r_w|^2) at the given values.
  double cost(const Values& values) const;

  // Builds a ceres::Problem over the values the factors touch (constant blocks held fixed) and
  // solves it in place. Throws std::invalid_argument if a factor names a missing key or a key
  // whose manifold differs from the factor's.
  SolveSummary solve(Values& values, const SolverOptions& options) const;

 private:
  std::vector<FactorPtr> factors_;
};

}  // namespace raillomer
