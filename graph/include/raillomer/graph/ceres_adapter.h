#pragma once
// The one adapter that presents any Factor to Ceres (graph core, item 2).
//
// Ceres 2.1 asks a CostFunction for Jacobians with respect to the AMBIENT parameters and then
// multiplies them by the manifold's PlusJacobian itself. Our factors give Jacobians with respect
// to the TANGENT space. The adapter forms
//     J_ambient = J_tangent * MinusJacobian(x)         (residualDim x ambient)
// where MinusJacobian(x) is the manifold's true derivative of Minus(., x) at x. Because every
// manifold satisfies MinusJacobian(x) * PlusJacobian(x) = I, Ceres recovers
//     J_ambient * PlusJacobian(x) = J_tangent
// exactly, while J_ambient stays a genuine derivative consistent with the manifold, so Ceres'
// GradientChecker and any tool that trusts the manifold work unchanged. Residual and Jacobians
// are whitened by the factor's noise model here; the robust kernel is handed to Ceres as a
// LossFunction (see lossFunctionFor).
#include <memory>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include "raillomer/graph/factor.h"

namespace raillomer {

class FactorCostFunction final : public ceres::CostFunction {
 public:
  explicit FactorCostFunction(std::shared_ptr<const Factor> factor);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  const Factor& factor() const { return *factor_; }

 private:
  std::shared_ptr<const Factor> factor_;
  std::vector<int> block_kind_;  // 1 pose, 2 rotation, 0 other: picks a fixed-size ambient product
  bool all_euclidean_ = true;  // then ambient == tangent and Jacobians pass straight through
};

// A new ceres::LossFunction for the factor's robust kernel, or nullptr when it has none.
ceres::LossFunction* lossFunctionFor(const Factor& factor);

}  // namespace raillomer
