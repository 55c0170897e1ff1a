#pragma once
// Internal to factors/: the inverse-depth landmark of VisualPointFactor and LidarDepthFactor.
// A point with bearing u_a (normalized, z = 1) and inverse depth rho in the camera of anchor
// keyframe a, seen from keyframe j, as the homogeneous point (h = rho p_cj):
//   g_ba = R_b_c u_a + rho t_b_c,  g_w = R_w_a g_ba + rho (p_w_a - p_w_j),  g_bj = R_j_w g_w,
//   h    = R_c_b (g_bj - rho t_b_c)
// (derivation in visual_point.h). Both residuals are a function of h (plus, for the depth
// factor, rho itself), so they share h and the chain of its Jacobians.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/so3.h"

namespace raillomer::factors::detail {

struct AnchoredPoint {
  // parameters: X_a, X_j, rho (and T_b_c when estimate_extrinsic), in the factors' block order.
  AnchoredPoint(const double* const* parameters, bool estimate_extrinsic, const Eigen::Isometry3d& T_b_c,
                const Eigen::Vector3d& u_a)
      : p_w_a(parameters[0]), p_w_j(parameters[1]), rho(parameters[2][0]) {
    if (estimate_extrinsic) {
      t_b_c = Eigen::Map<const Eigen::Vector3d>(parameters[3]);
      R_b_c = Eigen::Map<const Eigen::Quaterniond>(parameters[3] + 3).toRotationMatrix();
    } else {
      t_b_c = T_b_c.translation();
      R_b_c = T_b_c.rotation();
    }
    R_w_a = Eigen::Map<const Eigen::Quaterniond>(parameters[0] + 3).toRotationMatrix();
    R_j_w = Eigen::Map<const Eigen::Quaterniond>(parameters[1] + 3).toRotationMatrix().transpose();
    R_c_b = R_b_c.transpose();
    g_ba = R_b_c * u_a + rho * t_b_c;
    g_bj = R_j_w * (R_w_a * g_ba + rho * (p_w_a - p_w_j));
    h = R_c_b * (g_bj - rho * t_b_c);
  }

  // With D = dr/dh (rows x 3), the Jacobians of r through h, on the tangent spaces of the blocks
  // (poses [dp, dtheta], right perturbation): X_a, X_j, rho, T_b_c (when estimate_extrinsic).
  // jacobians[2] receives only the path through h (a residual that also depends on rho
  // directly adds that term itself). Null entries are skipped.
  template <int Rows>
  void chainJacobians(const Eigen::Matrix<double, Rows, 3, Rows == 1 ? Eigen::RowMajor : Eigen::ColMajor>& D,
                      const Eigen::Vector3d& u_a, bool estimate_extrinsic, double** jacobians) const {
    using MatR3 = Eigen::Matrix<double, Rows, 3, Rows == 1 ? Eigen::RowMajor : Eigen::ColMajor>;
    using MatR6 = Eigen::Matrix<double, Rows, 6, Eigen::RowMajor>;
    const MatR3 D_R_c_b = D * R_c_b;
    const MatR3 A = D_R_c_b * R_j_w;
    if (jacobians[0]) {
      Eigen::Map<MatR6> J(jacobians[0]);
      J.template leftCols<3>() = rho * A;
      J.template rightCols<3>() = -A * R_w_a * so3::hat(g_ba);
    }
    if (jacobians[1]) {
      Eigen::Map<MatR6> J(jacobians[1]);
      J.template leftCols<3>() = -rho * A;
      J.template rightCols<3>() = D_R_c_b * so3::hat(g_bj);
    }
    if (jacobians[2]) {
      Eigen::Map<Eigen::Matrix<double, Rows, 1>> J(jacobians[2]);
      J = D_R_c_b * (R_j_w * (R_w_a * t_b_c + p_w_a - p_w_j) - t_b_c);
    }
    if (estimate_extrinsic && jacobians[3]) {
      Eigen::Map<MatR6> J(jacobians[3]);
      const MatR3 A_w_a = A * R_w_a;  // D R_c_b R_j_w R_w_a
      J.template leftCols<3>() = rho * (A_w_a - D_R_c_b);
      J.template rightCols<3>() = D * so3::hat(h) - A_w_a * R_b_c * so3::hat(u_a);
    }
  }

  Eigen::Map<const Eigen::Vector3d> p_w_a, p_w_j;
  double rho;
  Eigen::Vector3d t_b_c, g_ba, g_bj, h;
  Eigen::Matrix3d R_b_c, R_w_a, R_j_w, R_c_b;
};

}  // namespace raillomer::factors::detail
