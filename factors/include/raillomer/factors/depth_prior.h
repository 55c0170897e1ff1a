#pragma once
// Depth prior on a visual point's inverse depth, from a depth assigned by LiDAR association
// (paper Sec. IV-C: "associate relative depth information to extracted feature points on image
// keyframes", after Huang et al. [17]). Block: inverse depth rho (vector1) of VisualPointFactor.
//     r = rho - 1 / depth_m                       (1-D, units 1/m)
//     dr/drho = 1
// depth_m is the point's z-depth in the ANCHOR camera (the same quantity as VisualPointFactor's
// 1/rho: LiDAR points are projected into the image and their camera z is read).
//
// Why inverse depth and not depth: the state is rho, so the residual is linear in it (constant
// Jacobian, exact Gauss-Newton step), stays defined at rho = 0, and a far LiDAR point, whose
// depth is least certain, pulls least. A depth sigma sigma_d [m] maps to first order to
// sigma_rho = sigma_d / depth^2 [1/m]; inverseDepthNoise() builds that noise model. A residual
// in depth (1/rho - d) would be singular at rho = 0 and non-linear everywhere.
//
// Departure from the paper: the paper does not write this residual; a prior on rho is the
// standard way (LIMO, Huang et al. [17]) to inject LiDAR depth into inverse-depth VIO.
#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class DepthPriorFactor final : public Factor {
 public:
  // Throws std::invalid_argument unless depth_m is finite and > 0.
  DepthPriorFactor(Key inverse_depth, double depth_m, NoiseModelPtr noise, RobustKernelPtr robust = nullptr);

  // Noise model of 1/depth from a depth sigma: sigma_rho = depth_sigma_m / depth_m^2.
  // Throws std::invalid_argument unless both are finite and > 0.
  static NoiseModelPtr inverseDepthNoise(double depth_m, double depth_sigma_m);

  std::string name() const override { return "depth_prior"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  // The residual is affine in one scalar block, so after whitening it is r = w rho - w / depth
  // with dr/drho = w (w = the noise model's 1-D square-root information, 1 without one): a
  // ceres::SizedCostFunction<1, 1> that does exactly that, two flops behind one virtual call,
  // instead of the generic adapter (whose fixed per-call cost is four times the factor's).
  ceres::CostFunction* newDedicatedCostFunction() const override;

  double depth() const { return depth_m_; }
  double inverseDepth() const { return inv_depth_; }

 private:
  double depth_m_;
  double inv_depth_;
};

}  // namespace raillomer::factors
