#pragma once
// A factor that is linear in the tangent coordinates of its blocks around fixed points x0_k:
//     r(x) = r0 + sum_k J_k Minus(x_k, x0_k)
// Its Jacobian for block k is J_k * d Minus(x_k (+) d, x0_k)/dd at d = 0 (the manifold's
// minusJacobianWrtFirst); with first-estimate Jacobians (fej) that factor is the identity, so the
// Jacobian stays J_k, the one at the linearization point. On vector blocks it is exactly linear,
// which makes it the test factor for linear-Gaussian problems; the marginalization prior is one.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "raillomer/graph/factor.h"

namespace raillomer {

class LinearFactor : public Factor {
 public:
  // J has residual rows and sum-of-tangent-dims columns, blocks in key order.
  LinearFactor(std::string name, std::vector<Key> keys, std::vector<ManifoldPtr> manifolds,
               std::vector<Eigen::VectorXd> x0, Eigen::MatrixXd J, Eigen::VectorXd r0, bool fej,
               NoiseModelPtr noise = nullptr);
  std::string name() const override { return name_; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  const std::vector<Eigen::VectorXd>& linearizationPoints() const { return x0_; }
  const Eigen::MatrixXd& jacobian() const { return J_; }
  const Eigen::VectorXd& residualAtLinearization() const { return r0_; }
  bool firstEstimateJacobians() const { return fej_; }

 private:
  std::string name_;
  std::vector<Eigen::VectorXd> x0_;
  std::vector<int> offsets_;
  Eigen::MatrixXd J_;
  Eigen::VectorXd r0_;
  bool fej_;
};

}  // namespace raillomer
