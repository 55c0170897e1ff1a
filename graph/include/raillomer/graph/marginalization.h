#pragma once
// Schur-complement marginalization (graph core, item 5; paper eq. 4, the prior r_P).
//
// Given the factors that touch the states to marginalize (m) and the kept states they also touch
// (k), the marginalizer linearizes them at the current values into
//     H = [Hmm Hmk; Hkm Hkk],  g = [gm; gk]
// and forms the Schur complement  H* = Hkk - Hkm Hmm^+ Hmk,  g* = gk - Hkm Hmm^+ gm.
// Keys of m that share no factor with each other (landmarks anchored in the marginalized frame)
// form a block-diagonal part of Hmm that is eliminated first, block by block, touching only the
// kept keys each one connects to, so 300 one-dimensional landmarks cost O(300), not O(300^3).
// H* is factored as H* = J^T J (pivoted LDL^T, semi-definite parts dropped) and the prior
//     r(x) = r0 + J [Minus(x_k, x0_k)]_k,   J^T r0 = g*
// is emitted over the kept keys, with linearization points x0_k stored per block (by key, never
// by address). Its Jacobian for block k is J_k * d Minus(x_k (+) d, x0_k)/dd; with
// first-estimate Jacobians (FEJ) that last factor is the identity, i.e. the Jacobian stays the
// one of the linearization point.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "raillomer/graph/factor.h"
#include "raillomer/graph/linear_factor.h"
#include "raillomer/graph/values.h"

namespace raillomer {

class MarginalizationPrior final : public LinearFactor {
 public:
  MarginalizationPrior(std::vector<Key> keys, std::vector<ManifoldPtr> manifolds, std::vector<Eigen::VectorXd> x0,
                       Eigen::MatrixXd J, Eigen::VectorXd r0, bool first_estimate_jacobians)
      : LinearFactor("marginalization_prior", std::move(keys), std::move(manifolds), std::move(x0), std::move(J),
                     std::move(r0), first_estimate_jacobians) {}
};

struct MarginalizationOptions {
  bool first_estimate_jacobians = false;
  // Relative eigenvalue / pivot threshold below which a direction is treated as unconstrained.
  double rank_threshold = 1e-12;
};

struct MarginalizationReport {
  std::vector<Key> marginalized_keys;
  std::vector<Key> kept_keys;          // blocks of the new prior
  int factors_absorbed = 0;
  int marginalized_dim = 0;            // tangent dimension of Hmm
  int marginalized_rank = 0;           // numerical rank of Hmm
  double marginalized_condition = 0.0; // largest / smallest kept eigenvalue of Hmm's dense part
  int prior_dim = 0;                   // tangent dimension of the kept blocks
  int prior_rank = 0;                  // rank of H* (rows of the prior)
  std::string summary() const;
};

struct MarginalizationResult {
  std::shared_ptr<MarginalizationPrior> prior;  // null if no kept key is connected
  MarginalizationReport report;
};

// Marginalizes `marg_keys` out of `factors` (only the factors that touch them are used).
MarginalizationResult marginalize(const std::vector<FactorPtr>& factors, const Values& values,
                                  const std::vector<Key>& marg_keys, const MarginalizationOptions& options = {});

}  // namespace raillomer
