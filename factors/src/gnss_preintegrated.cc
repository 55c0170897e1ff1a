#include "raillomer/factors/gnss_preintegrated.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {

GnssPreintegratedFactor::GnssPreintegratedFactor(Key pose_k, Key velocity_k, const PartialPreintegration& pre,
                                                 const Eigen::Vector3d& z_w, const Eigen::Vector3d& p_b_ant,
                                                 double gravity_mps2, NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({pose_k, velocity_k}, {manifolds::pose(), manifolds::vector(3)}, 3, std::move(noise), std::move(robust)),
      uses_bias_(false),
      pre_(pre),
      z_w_(z_w),
      p_b_ant_(p_b_ant) {
  init(gravity_mps2);
}

GnssPreintegratedFactor::GnssPreintegratedFactor(Key pose_k, Key velocity_k, Key bias_k,
                                                 const PartialPreintegration& pre, const Eigen::Vector3d& z_w,
                                                 const Eigen::Vector3d& p_b_ant, double gravity_mps2,
                                                 NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({pose_k, velocity_k, bias_k}, {manifolds::pose(), manifolds::vector(3), manifolds::vector(6)}, 3,
             std::move(noise), std::move(robust)),
      uses_bias_(true),
      pre_(pre),
      z_w_(z_w),
      p_b_ant_(p_b_ant) {
  init(gravity_mps2);
}

void GnssPreintegratedFactor::init(double gravity_mps2) {
  std::ostringstream os;
  if (!std::isfinite(pre_.dt) || pre_.dt < 0.0) {
    os << "gnss_preintegrated: partial preintegration dt = " << pre_.dt
       << " s; expected a finite t_g - t_k >= 0 (the fix must not precede keyframe k)";
  } else if (!(gravity_mps2 > 0.0) || !std::isfinite(gravity_mps2)) {
    os << "gnss_preintegrated: gravity = " << gravity_mps2 << " m/s^2; expected a finite positive g";
  } else if (!(pre_.gamma.norm() > 0.0) || !std::isfinite(pre_.gamma.norm())) {
    os << "gnss_preintegrated: partial rotation gamma = [" << pre_.gamma.coeffs().transpose()
       << "] (xyzw); expected a non-zero finite quaternion";
  }
  if (!os.str().empty()) throw std::invalid_argument(os.str());
  pre_.gamma.normalize();
  gravity_mps2_ = gravity_mps2;
  Gamma_ = pre_.gamma.toRotationMatrix();
  gravity_offset_w_ = Eigen::Vector3d(0.0, 0.0, -0.5 * gravity_mps2 * pre_.dt * pre_.dt);
}

Eigen::Matrix3d GnssPreintegratedFactor::combinedCovariance(const Eigen::Matrix3d& cov_fix_w,
                                                            const Eigen::Matrix3d& R_w_bk,
                                                            const PartialPreintegration& pre) {
  return cov_fix_w + R_w_bk * pre.cov_alpha * R_w_bk.transpose();
}

bool GnssPreintegratedFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_k(parameters[0]);
  const Eigen::Matrix3d R_k = Eigen::Map<const Eigen::Quaterniond>(parameters[0] + 3).toRotationMatrix();
  const Eigen::Map<const Eigen::Vector3d> v_k(parameters[1]);

  Eigen::Vector3d alpha = pre_.alpha;
  Eigen::Matrix3d Gamma = Gamma_;
  Eigen::Vector3d phi = Eigen::Vector3d::Zero();
  if (uses_bias_) {
    const Eigen::Map<const Eigen::Vector3d> b_a(parameters[2]);
    const Eigen::Map<const Eigen::Vector3d> b_g(parameters[2] + 3);
    const Eigen::Vector3d dbg = b_g - pre_.bg0;
    alpha += pre_.dalpha_dba * (b_a - pre_.ba0) + pre_.dalpha_dbg * dbg;
    phi = pre_.dgamma_dbg * dbg;
    Gamma = Gamma_ * so3::exp<double>(phi);
  }
  const Eigen::Vector3d w = alpha + Gamma * p_b_ant_;
  Eigen::Map<Eigen::Vector3d>{residual} = p_k + pre_.dt * v_k + gravity_offset_w_ + R_k * w - z_w_;

  if (!jacobians) return true;
  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>().setIdentity();
    J.rightCols<3>() = -R_k * so3::hat<double>(w);
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = pre_.dt * Eigen::Matrix3d::Identity();
  }
  if (uses_bias_ && jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> J(jacobians[2]);
    J.leftCols<3>() = R_k * pre_.dalpha_dba;
    J.rightCols<3>() =
        R_k * (pre_.dalpha_dbg - Gamma * so3::hat<double>(p_b_ant_) * so3::rightJacobian(phi) * pre_.dgamma_dbg);
  }
  return true;
}

}  // namespace raillomer::factors
