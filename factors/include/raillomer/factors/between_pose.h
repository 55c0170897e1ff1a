#pragma once
// Relative-pose (between) factor: a measured T_i_j = T_w_i^-1 T_w_j (e.g. scan matching or
// odometry), blocks x_i and x_j, residual in the pose tangent order [dp, dtheta]:
//     p_ij = R_i^T (p_j - p_i),  R_ij = R_i^T R_j
//     r_p = R_m^T (p_ij - p_m)
//     r_theta = Log(R_m^T R_ij)
// Jacobians (right perturbation R (+) d = R Exp(d), additive position in W):
//     dr_p/ddp_i = -R_m^T R_i^T          dr_p/ddtheta_i = R_m^T [p_ij]x
//     dr_p/ddp_j =  R_m^T R_i^T          dr_p/ddtheta_j = 0
//     dr_theta/ddp_* = 0
//     dr_theta/ddtheta_i = -Jr^-1(r_theta) R_ij^T     (R_ij -> Exp(-d) R_ij = R_ij Exp(-R_ij^T d))
//     dr_theta/ddtheta_j =  Jr^-1(r_theta)
#include <Eigen/Geometry>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class BetweenPoseFactor final : public Factor {
 public:
  BetweenPoseFactor(Key pose_i, Key pose_j, const Eigen::Isometry3d& T_i_j, NoiseModelPtr noise,
                    RobustKernelPtr robust = nullptr);
  std::string name() const override { return "between_pose"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;
  const Eigen::Isometry3d& measurement() const { return T_i_j_; }

 private:
  Eigen::Isometry3d T_i_j_;
  Eigen::Matrix3d R_m_t_;  // R_m^T
};

}  // namespace raillomer::factors
