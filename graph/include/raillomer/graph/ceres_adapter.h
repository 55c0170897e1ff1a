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
//
// Cost per Evaluate (it runs for every factor in every iteration): no heap allocation, and
//  - all blocks Euclidean with isotropic/diagonal noise: the factor writes straight into Ceres'
//    buffers, which are then scaled row by row (the whole fixed cost is two virtual calls);
//  - a general square-root information R (e.g. the 19x19 triangular one of the IMU factor):
//    all requested tangent Jacobian blocks are placed side by side in one residualDim x
//    (sum of tangent dims) matrix and whitened in ONE product (NoiseModel::whitenJacobian),
//    then mapped to ambient with fixed-size kernels for pose and rotation blocks.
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

  // Which ambient map a block takes (chosen once, at construction).
  enum class BlockKind { Euclidean, Pose, Rotation, OtherManifold };

 private:
  struct Block {
    BlockKind kind;
    int tangent;  // tangent size
    int ambient;  // ambient size
  };
  bool evaluateGeneral(double const* const* parameters, double* residuals, double** jacobians) const;

  std::shared_ptr<const Factor> factor_;
  std::vector<Block> blocks_;
  bool all_euclidean_ = true;  // then ambient == tangent and Jacobians pass straight through
};

// A new cost function for the factor: its dedicated one when it has one
// (Factor::newDedicatedCostFunction), otherwise a FactorCostFunction. The caller owns it.
ceres::CostFunction* newCostFunction(const std::shared_ptr<const Factor>& factor);

// A new ceres::LossFunction for the factor's robust kernel, or nullptr when it has none.
ceres::LossFunction* lossFunctionFor(const Factor& factor);

}  // namespace raillomer
