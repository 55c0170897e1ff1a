#include "raillomer/factors/depth_prior.h"

#include <cmath>

#include <ceres/sized_cost_function.h>
#include <stdexcept>
#include <string>

namespace raillomer::factors {
namespace {

void checkPositive(double v, const char* what) {
  if (!(std::isfinite(v) && v > 0.0))
    throw std::invalid_argument(std::string("DepthPriorFactor: ") + what + " must be finite and > 0, got " +
                                std::to_string(v));
}

double checkedDepth(double depth_m) {
  checkPositive(depth_m, "depth_m");
  return depth_m;
}

// Whitened r = w rho - w / depth; the vector(1) manifold's ambient and tangent Jacobians coincide.
class DepthPriorCost final : public ceres::SizedCostFunction<1, 1> {
 public:
  DepthPriorCost(double w, double inv_depth) : w_(w), offset_(w * inv_depth) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    residuals[0] = w_ * parameters[0][0] - offset_;
    if (jacobians && jacobians[0]) jacobians[0][0] = w_;
    return true;
  }

 private:
  double w_, offset_;
};

}  // namespace

DepthPriorFactor::DepthPriorFactor(Key inverse_depth, double depth_m, NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({inverse_depth}, {manifolds::vector(1)}, 1, std::move(noise), std::move(robust)),
      depth_m_(checkedDepth(depth_m)),
      inv_depth_(1.0 / depth_m_) {}

NoiseModelPtr DepthPriorFactor::inverseDepthNoise(double depth_m, double depth_sigma_m) {
  checkPositive(depth_m, "depth_m");
  checkPositive(depth_sigma_m, "depth_sigma_m");
  return NoiseModel::isotropic(1, depth_sigma_m / (depth_m * depth_m));
}

bool DepthPriorFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  residual[0] = parameters[0][0] - inv_depth_;
  if (jacobians && jacobians[0]) jacobians[0][0] = 1.0;
  return true;
}

}  // namespace raillomer::factors

namespace raillomer::factors {

ceres::CostFunction* DepthPriorFactor::newDedicatedCostFunction() const {
  double w = 1.0;
  if (noise()) noise()->whitenResidual(&w);  // any 1-D model (isotropic, diagonal, R) is a scalar
  return new DepthPriorCost(w, inv_depth_);
}

}  // namespace raillomer::factors
