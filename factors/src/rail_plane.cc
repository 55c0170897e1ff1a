#include "raillomer/factors/rail_plane.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "raillomer/factors/heading.h"
#include "raillomer/graph/so3.h"

namespace raillomer::factors {
namespace {

// Unit normal and offset with d >= 0; throws naming which plane is bad.
void canonicalPlane(const char* which, const Eigen::Vector3d& n, double d, Eigen::Vector3d* n_out, double* d_out) {
  const double len = n.norm();
  if (!(len > 0.0) || !std::isfinite(len) || !std::isfinite(d)) {
    std::ostringstream os;
    os << "rail_plane: plane " << which << " has normal [" << n.transpose() << "] and offset " << d
       << "; expected a finite non-zero normal and a finite offset";
    throw std::invalid_argument(os.str());
  }
  const double sign = d < 0.0 ? -1.0 : 1.0;
  *n_out = (sign / len) * n;
  *d_out = (sign / len) * d;
}

}  // namespace

RailPlaneFactor::RailPlaneFactor(Key pose_k, Key pose_k1, const Eigen::Vector3d& n_k_l, double d_k_l,
                                 const Eigen::Vector3d& n_k1_l, double d_k1_l, const Eigen::Isometry3d& T_b_l,
                                 NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({pose_k, pose_k1}, {manifolds::pose(), manifolds::pose()}, 3, std::move(noise), std::move(robust)),
      estimates_extrinsic_(false),
      R_b_l_(T_b_l.rotation()),
      t_b_l_(T_b_l.translation()) {
  init(n_k_l, d_k_l, n_k1_l, d_k1_l);
}

RailPlaneFactor::RailPlaneFactor(Key pose_k, Key pose_k1, Key extrinsic, const Eigen::Vector3d& n_k_l, double d_k_l,
                                 const Eigen::Vector3d& n_k1_l, double d_k1_l, NoiseModelPtr noise,
                                 RobustKernelPtr robust)
    : Factor({pose_k, pose_k1, extrinsic}, {manifolds::pose(), manifolds::pose(), manifolds::pose()}, 3,
             std::move(noise), std::move(robust)),
      estimates_extrinsic_(true),
      R_b_l_(Eigen::Matrix3d::Identity()),
      t_b_l_(Eigen::Vector3d::Zero()) {
  init(n_k_l, d_k_l, n_k1_l, d_k1_l);
}

void RailPlaneFactor::init(const Eigen::Vector3d& n_k, double d_k, const Eigen::Vector3d& n_k1, double d_k1) {
  canonicalPlane("m_k (scan k)", n_k, d_k, &n_k_, &d_k_);
  canonicalPlane("m_k+1 (scan k+1)", n_k1, d_k1, &n_m_, &d_m_);
  Bt_ = UnitVectorManifold::tangentBasis(n_m_).transpose();
}

void RailPlaneFactor::transformPlane(const Eigen::Isometry3d& T_a_b, const Eigen::Vector3d& n_b, double d_b,
                                     Eigen::Vector3d* n_a, double* d_a) {
  *n_a = T_a_b.rotation() * n_b;
  *d_a = d_b - n_a->dot(T_a_b.translation());
}

bool RailPlaneFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_k(parameters[0]);
  const Eigen::Matrix3d R_k = Eigen::Map<const Eigen::Quaterniond>(parameters[0] + 3).toRotationMatrix();
  const Eigen::Map<const Eigen::Vector3d> p_k1(parameters[1]);
  const Eigen::Matrix3d R_k1 = Eigen::Map<const Eigen::Quaterniond>(parameters[1] + 3).toRotationMatrix();
  Eigen::Matrix3d R_bl = R_b_l_;
  Eigen::Vector3d t_bl = t_b_l_;
  if (estimates_extrinsic_) {
    R_bl = Eigen::Map<const Eigen::Quaterniond>(parameters[2] + 3).toRotationMatrix();
    t_bl = Eigen::Map<const Eigen::Vector3d>(parameters[2]);
  }

  const Eigen::Vector3d m_b = R_bl * n_k_;
  const Eigen::Vector3d n_w = R_k * m_b;
  const Eigen::Vector3d w1 = R_k1.transpose() * n_w;
  const Eigen::Vector3d y = R_bl.transpose() * w1;
  const Eigen::Vector3d q = p_k1 - p_k + (R_k1 - R_k) * t_bl;
  const double d_pred = d_k_ + n_w.dot(q);

  const Eigen::Vector2d a = Bt_ * y;
  const double c = n_m_.dot(y);
  const double s2 = a.squaredNorm();
  const double s = std::sqrt(s2);
  const double theta = std::atan2(s, c);
  // theta / s -> 1 / c as s -> 0 (c > 0 there: same-side normals after canonicalization).
  const double small_angle = 1e-8;  // rad; below it theta/s == 1/c to double precision
  const double k = s > small_angle ? theta / s : 1.0 / c;

  Eigen::Map<Eigen::Vector3d> r(residual);
  r.head<2>() = k * a;
  r[2] = d_pred - d_m_;

  if (!jacobians) return true;

  // dr_n/dy (2x3).
  const double rho2 = s2 + c * c;
  Eigen::Matrix2d dr_da = k * Eigen::Matrix2d::Identity();
  if (s > small_angle) {
    const double h = (s * c / rho2 - theta) / (s2 * s);
    dr_da += h * a * a.transpose();
  }
  const Eigen::Matrix<double, 2, 3> dr_dy = dr_da * Bt_ - (a / rho2) * n_m_.transpose();
  const Eigen::Matrix3d R_bl_t = R_bl.transpose();
  const Eigen::Matrix3d R_k1_t = R_k1.transpose();

  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> J(jacobians[0]);
    const Eigen::Matrix3d R_k_mb = R_k * so3::hat<double>(m_b);
    J.topLeftCorner<2, 3>().setZero();
    J.topRightCorner<2, 3>() = -(dr_dy * (R_bl_t * R_k1_t)) * R_k_mb;
    J.bottomLeftCorner<1, 3>() = -n_w.transpose();
    J.bottomRightCorner<1, 3>() =
        -q.transpose() * R_k_mb + (n_w.transpose() * R_k) * so3::hat<double>(t_bl);
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> J(jacobians[1]);
    J.topLeftCorner<2, 3>().setZero();
    J.topRightCorner<2, 3>() = (dr_dy * R_bl_t) * so3::hat<double>(w1);
    J.bottomLeftCorner<1, 3>() = n_w.transpose();
    J.bottomRightCorner<1, 3>() = -(n_w.transpose() * R_k1) * so3::hat<double>(t_bl);
  }
  if (estimates_extrinsic_ && jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> J(jacobians[2]);
    const Eigen::Matrix3d A = R_bl_t * R_k1_t * R_k * R_bl;
    const Eigen::Matrix3d hat_nk = so3::hat<double>(n_k_);
    J.topLeftCorner<2, 3>().setZero();
    J.topRightCorner<2, 3>() = dr_dy * (so3::hat<double>(y) - A * hat_nk);
    J.bottomLeftCorner<1, 3>() = n_w.transpose() * (R_k1 - R_k);
    J.bottomRightCorner<1, 3>() = -(q.transpose() * R_k * R_bl) * hat_nk;
  }
  return true;
}

LidarPlane carryPlaneAlongCurve(const Eigen::Vector3d& n_k_l, double d_k_l, const Eigen::Vector3d& x_t_l,
                                const Eigen::Isometry3d& T_w_bk, const Eigen::Isometry3d& T_w_bk1,
                                const Eigen::Isometry3d& T_b_l, const Eigen::Vector3d& forward_b) {
  const double norm = n_k_l.norm();
  if (!(norm > 0.0) || !std::isfinite(norm) || !std::isfinite(d_k_l))
    throw std::invalid_argument("carryPlaneAlongCurve: the plane normal must be finite and non-zero");
  const double sign = d_k_l < 0.0 ? -1.0 : 1.0;
  LidarPlane out{sign * n_k_l / norm, sign * d_k_l / norm};
  const Eigen::Isometry3d T_w_lk = T_w_bk * T_b_l;
  const Eigen::Vector3d n_w = T_w_lk.rotation() * out.n_l;
  const Eigen::Vector3d o_k = T_w_lk.translation();
  const Eigen::Vector3d o_k1 = (T_w_bk1 * T_b_l).translation();
  const Eigen::Vector3d c(o_k1.x() - o_k.x(), o_k1.y() - o_k.y(), 0.0);
  const double l = c.norm();
  // Standing, or a plane too steep to be a track's (the detector rejects those long before).
  if (l < 1e-6 || std::fabs(n_w.z()) < 0.5) return out;
  const double dpsi = angleDifference(headingOf(T_w_bk1.rotation(), forward_b), headingOf(T_w_bk.rotation(), forward_b));
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d t = Eigen::AngleAxisd(-0.5 * dpsi, z) * (c / l);
  const double half = 0.5 * dpsi;
  const double s = std::fabs(half) < 1e-8 ? l : l * half / std::sin(half);
  const Eigen::Vector3d x_t = T_w_lk * x_t_l;
  const double h = -(s * n_w.dot(t) + dpsi * n_w.dot(z.cross(x_t - o_k))) / n_w.z();
  const Eigen::Vector3d n_new = Eigen::AngleAxisd(dpsi, z) * n_w;
  out.n_l = T_w_lk.rotation().transpose() * n_new;
  out.d_l = out.d_l - n_new.dot(c) - n_new.z() * h;
  return out;
}

}  // namespace raillomer::factors
