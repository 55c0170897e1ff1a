#pragma once
// GNSS position with antenna lever arm, at a keyframe's own time:
//     r = p_w_b + R_w_b p_b_ant - z_w          (3-D, block: pose x_i)
// z_w is the fix in the local ENU frame W (io::LocalEnu), p_b_ant the antenna phase centre in B.
// This is the paper's GNSS term when the fix time equals the keyframe time; the form for a fix
// between keyframes (partial preintegration, the paper's second eq. 16) is GnssPreintegratedFactor.
//
// Jacobians (right perturbation, tangent [dp, dtheta]):
//     dr/ddp = I
//     R Exp(dtheta) p_ant ~= R p_ant + R [dtheta]x p_ant = R p_ant - R [p_ant]x dtheta
//  => dr/ddtheta = -R_w_b [p_b_ant]x
#include <Eigen/Core>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class GnssPositionFactor final : public Factor {
 public:
  GnssPositionFactor(Key pose, const Eigen::Vector3d& z_w, const Eigen::Vector3d& p_b_ant, NoiseModelPtr noise,
                     RobustKernelPtr robust = nullptr);
  std::string name() const override { return "gnss_position"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  const Eigen::Vector3d& measurement() const { return z_w_; }
  const Eigen::Vector3d& leverArm() const { return p_b_ant_; }

 private:
  Eigen::Vector3d z_w_;
  Eigen::Vector3d p_b_ant_;
};

}  // namespace raillomer::factors
