#pragma once
// AutoDiff reference residuals for the analytic factors, as templated Ceres functors over the
// SAME ambient parameterization the adapter uses (pose block [px py pz qx qy qz qw], 7 ambient).
// bench_graph_factors times FactorCostFunction against ceres::AutoDiffCostFunction of these, and
// tests/factors checks that both give the same residual and ambient Jacobian, so the benchmark
// compares equals.
//
// Why the quaternion is normalized inside: the adapter's ambient Jacobian is
// J_tangent * MinusJacobian(x), and MinusJacobian(x) q = 0 (Minus is invariant to the scale of
// q), i.e. it is the derivative of a residual that depends on q / |q| only. Differentiating the
// residual of the unnormalized q would add a radial column (a non-unit quaternion is not a
// rotation), and the two ambient Jacobians would differ off the tangent directions. With
// q / |q| both are the unique derivative that vanishes along q and matches J_tangent along the
// tangent directions.
//
// Whitening is diagonal (1/sigma per row) on both sides, as with a NoiseModel::diagonal.
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <ceres/jet.h>

#include "raillomer/graph/so3.h"

namespace raillomer::reference {

// The value part of a scalar or a ceres::Jet (for a branch that only picks a constant).
inline double valueOf(double x) { return x; }
template <typename T, int N>
double valueOf(const ceres::Jet<T, N>& x) {
  return valueOf(x.a);
}

// r = diag(1/sigma) (p_w_b + R_w_b p_b_ant - z_w), as factors::GnssPositionFactor.
struct GnssPositionResidual {
  Eigen::Vector3d z_w;
  Eigen::Vector3d p_b_ant;
  Eigen::Vector3d inv_sigma;

  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_w_b(pose);
    const Eigen::Quaternion<T> q_w_b = Eigen::Map<const Eigen::Quaternion<T>>(pose + 3).normalized();
    const Eigen::Matrix<T, 3, 1> r = p_w_b + q_w_b * p_b_ant.cast<T>() - z_w.cast<T>();
    for (int k = 0; k < 3; ++k) residual[k] = r[k] * T(inv_sigma[k]);
    return true;
  }
};

// r = (1/sigma) wrap(atan2(d_y, d_x) - psi_ref), d = R_w_b a_b (a_b unit), as
// factors::HeadingFactor. The wrap is a constant offset of 2 pi k where it applies, so it is
// taken on the value only.
struct HeadingResidual {
  Eigen::Vector3d a_b;
  double psi_ref;
  double inv_sigma;

  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const Eigen::Quaternion<T> q_w_b = Eigen::Map<const Eigen::Quaternion<T>>(pose + 3).normalized();
    const Eigen::Matrix<T, 3, 1> d = q_w_b * a_b.cast<T>();
    T r = atan2(d.y(), d.x()) - T(psi_ref);
    const double v = valueOf(r);  // the value, to pick the 2 pi k offset
    const double wrapped = std::remainder(v, 2.0 * M_PI);
    r += T((wrapped <= -M_PI ? wrapped + 2.0 * M_PI : wrapped) - v);
    residual[0] = r * T(inv_sigma);
    return true;
  }
};

// r = (1/sigma) (e_z . (R_w_b l_b) - c_ref) (l_b unit), as factors::CrossLevelFactor.
struct CrossLevelResidual {
  Eigen::Vector3d l_b;
  double c_ref;
  double inv_sigma;

  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const Eigen::Quaternion<T> q_w_b = Eigen::Map<const Eigen::Quaternion<T>>(pose + 3).normalized();
    const Eigen::Matrix<T, 3, 1> l_w = q_w_b * l_b.cast<T>();
    residual[0] = (l_w.z() - T(c_ref)) * T(inv_sigma);
    return true;
  }
};

// r = diag(1/sigma) [R_m^T (R_i^T (p_j - p_i) - p_m), Log(R_m^T R_i^T R_j)], as
// factors::BetweenPoseFactor.
struct BetweenPoseResidual {
  Eigen::Quaterniond q_m;  // measured rotation of T_i_j
  Eigen::Vector3d p_m;     // measured translation of T_i_j
  Eigen::Matrix<double, 6, 1> inv_sigma;

  template <typename T>
  bool operator()(const T* pose_i, const T* pose_j, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_i(pose_i);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_j(pose_j);
    const Eigen::Quaternion<T> q_i = Eigen::Map<const Eigen::Quaternion<T>>(pose_i + 3).normalized();
    const Eigen::Quaternion<T> q_j = Eigen::Map<const Eigen::Quaternion<T>>(pose_j + 3).normalized();
    const Eigen::Quaternion<T> q_m_inv = q_m.conjugate().cast<T>();
    const Eigen::Quaternion<T> q_i_inv = q_i.conjugate();
    const Eigen::Matrix<T, 3, 1> p_ij = q_i_inv * (p_j - p_i);
    const Eigen::Matrix<T, 3, 1> r_p = q_m_inv * (p_ij - p_m.cast<T>());
    const Eigen::Matrix<T, 3, 1> r_theta = so3::logQuat<T>(q_m_inv * (q_i_inv * q_j));
    for (int k = 0; k < 3; ++k) {
      residual[k] = r_p[k] * T(inv_sigma[k]);
      residual[k + 3] = r_theta[k] * T(inv_sigma[k + 3]);
    }
    return true;
  }
};

}  // namespace raillomer::reference
