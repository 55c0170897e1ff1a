#pragma once
// Dense linearization of a set of factors at the current values: the Gauss-Newton system
// H = sum J_w^T J_w, g = sum J_w^T r_w over a chosen key ordering (tangent coordinates, whitened,
// robust-corrected as Ceres does). Used by the marginalizer and for marginal covariances.
#include <map>
#include <vector>

#include <Eigen/Core>

#include "raillomer/graph/factor.h"
#include "raillomer/graph/values.h"

namespace raillomer {

struct KeyOrdering {
  std::vector<Key> keys;
  std::vector<int> offsets;  // tangent offset of each key
  std::vector<int> dims;     // tangent dimension of each key
  std::map<Key, int> index;  // key -> position in keys
  int total = 0;
  void append(Key k, int dim);
  bool contains(Key k) const { return index.count(k) != 0; }
};

KeyOrdering makeOrdering(const std::vector<Key>& keys, const Values& values);

struct LinearSystem {
  Eigen::MatrixXd H;  // total x total
  Eigen::VectorXd g;  // gradient J^T r
  double cost = 0.0;  // 1/2 sum rho(|r_w|^2)
};

// Every factor must touch only keys in the ordering (throws std::invalid_argument otherwise).
// Keys held constant in `values` are still linearized (callers choose the ordering).
LinearSystem linearize(const std::vector<FactorPtr>& factors, const Values& values, const KeyOrdering& ordering);

// Marginal covariance of `keys` (tangent coordinates, in that order) from the full information
// of `factors` over `all_keys`.
Eigen::MatrixXd marginalCovariance(const std::vector<FactorPtr>& factors, const Values& values,
                                   const std::vector<Key>& all_keys, const std::vector<Key>& keys);

}  // namespace raillomer
