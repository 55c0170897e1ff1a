#pragma once
// The generic on-manifold Jacobian checker (graph core, item 3): a public tool for anyone's
// factors. It compares a factor's analytic tangent Jacobians with central differences taken
// THROUGH EACH BLOCK'S MANIFOLD PLUS:
//     J_num[:, k] = (r(x (+) h e_k) - r(x (+) -h e_k)) / (2 h)
// on the unwhitened residual, at a caller-supplied point or at random points around it, and
// reports per block the max absolute and relative error and the worst row/column.
//
// An entry passes when |J_a - J_n| <= abs_tol + rel_tol * max(|J_a|, |J_n|). Central
// differences have truncation error O(h^2 |r'''|) and round-off O(eps |r| / h); with h = 1e-6
// on residuals of order 1..1e3 both stay below ~1e-7, so the defaults (abs 1e-6, rel 1e-5) do
// not mask a wrong Jacobian entry, which is typically off by O(1).
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "raillomer/graph/factor.h"
#include "raillomer/graph/values.h"

namespace raillomer {

struct JacobianCheckOptions {
  double step = 1e-6;     // h, in tangent units
  double abs_tol = 1e-6;
  double rel_tol = 1e-5;
};

struct BlockJacobianError {
  int block = 0;
  Key key = 0;
  double max_abs_error = 0.0;
  double max_rel_error = 0.0;
  int worst_row = -1;
  int worst_col = -1;
  double analytic = 0.0;  // entries at the worst (row, col)
  double numeric = 0.0;
  bool ok = true;
};

struct JacobianCheckReport {
  bool ok = true;
  bool evaluated = true;  // false if the factor refused to evaluate at some point
  int points = 0;         // linearization points checked
  std::vector<BlockJacobianError> blocks;  // worst over all points, per block
  std::string factor_name;
  // Multi-line, names the factor, block, key and worst entry; use it as a test's failure text.
  std::string summary() const;
};

// Checks at one point: parameters[i] points at block i's ambient values.
JacobianCheckReport checkJacobians(const Factor& factor, const std::vector<const double*>& parameters,
                                   const JacobianCheckOptions& options = {});

// Checks at the factor's keys in `values`.
JacobianCheckReport checkJacobians(const Factor& factor, const Values& values,
                                   const JacobianCheckOptions& options = {});

// Checks at `count` random points x_i (+) sigma_i * N(0, I), around the given base point
// (one tangent sigma per block; seed fixed for reproducibility). The report holds the worst
// error per block over all points.
JacobianCheckReport checkJacobiansAtRandomPoints(const Factor& factor, const std::vector<Eigen::VectorXd>& base,
                                                 const std::vector<double>& tangent_sigma, int count,
                                                 std::uint64_t seed, const JacobianCheckOptions& options = {});

}  // namespace raillomer
