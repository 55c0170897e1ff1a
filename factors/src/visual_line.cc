#include "raillomer/factors/visual_line.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "raillomer/graph/so3.h"

namespace raillomer::factors {
namespace {

using Mat23 = Eigen::Matrix<double, 2, 3>;

// Numerical-zero guard, not a tuning threshold: |l_xy| <= kDegenerate (|m_c| + |d_c|) means the
// line passes within ~1e-12 m of the camera centre or lies in its focal plane to ~1e-12 rad
// (cos/sin of phi and the quaternion round-off leave ~1e-16 there instead of an exact zero).
constexpr double kDegenerate = 1e-12;

void checkEndpoints(const Eigen::Vector2d& s, const Eigen::Vector2d& e) {
  if (!s.allFinite() || !e.allFinite())
    throw std::invalid_argument("VisualLineFactor: segment endpoints must be finite");
  if (s == e)
    throw std::invalid_argument("VisualLineFactor: segment endpoints coincide; a segment needs two distinct points");
}

void checkKeysDistinct(const std::vector<Key>& keys) {
  for (size_t i = 0; i < keys.size(); ++i)
    for (size_t k = i + 1; k < keys.size(); ++k)
      if (keys[i] == keys[k])
        throw std::invalid_argument("VisualLineFactor: blocks " + std::to_string(i) + " and " + std::to_string(k) +
                                    " share key " + keyString(keys[i]));
}

}  // namespace

VisualLineFactor::VisualLineFactor(Key pose, Key line, const Eigen::Vector2d& start_uv, const Eigen::Vector2d& end_uv,
                                   const Eigen::Isometry3d& T_b_c, NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({pose, line}, {manifolds::pose(), manifolds::line()}, 2, std::move(noise), std::move(robust)),
      s_(start_uv.x(), start_uv.y(), 1.0),
      e_(end_uv.x(), end_uv.y(), 1.0),
      T_b_c_(T_b_c),
      estimate_extrinsic_(false) {
  checkKeysDistinct(keys());
  checkEndpoints(start_uv, end_uv);
  if (!T_b_c.matrix().allFinite()) throw std::invalid_argument("VisualLineFactor: T_b_c must be finite");
}

VisualLineFactor::VisualLineFactor(Key pose, Key line, Key extrinsic, const Eigen::Vector2d& start_uv,
                                   const Eigen::Vector2d& end_uv, NoiseModelPtr noise, RobustKernelPtr robust)
    : Factor({pose, line, extrinsic}, {manifolds::pose(), manifolds::line(), manifolds::pose()}, 2, std::move(noise),
             std::move(robust)),
      s_(start_uv.x(), start_uv.y(), 1.0),
      e_(end_uv.x(), end_uv.y(), 1.0),
      estimate_extrinsic_(true) {
  checkKeysDistinct(keys());
  checkEndpoints(start_uv, end_uv);
}

bool VisualLineFactor::evaluate(const double* const* parameters, double* residual, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> p_w_b(parameters[0]);
  const Eigen::Map<const Eigen::Quaterniond> q_w_b(parameters[0] + 3);
  const Eigen::Map<const Eigen::Quaterniond> q_U(parameters[1]);
  const double phi = parameters[1][4];
  Eigen::Matrix3d R_b_c;
  Eigen::Vector3d t_b_c;
  if (estimate_extrinsic_) {
    t_b_c = Eigen::Map<const Eigen::Vector3d>(parameters[2]);
    R_b_c = Eigen::Map<const Eigen::Quaterniond>(parameters[2] + 3).toRotationMatrix();
  } else {
    t_b_c = T_b_c_.translation();
    R_b_c = T_b_c_.rotation();
  }
  const Eigen::Matrix3d U = q_U.toRotationMatrix();
  const double c_phi = std::cos(phi);
  const double s_phi = std::sin(phi);
  const Eigen::Vector3d m_w = c_phi * U.col(0);
  const Eigen::Vector3d d_w = s_phi * U.col(1);

  const Eigen::Matrix3d R_b_w = q_w_b.toRotationMatrix().transpose();
  const Eigen::Matrix3d R_c_b = R_b_c.transpose();
  const Eigen::Vector3d m_b = R_b_w * (m_w - p_w_b.cross(d_w));
  const Eigen::Vector3d d_b = R_b_w * d_w;
  const Eigen::Vector3d l = R_c_b * (m_b - t_b_c.cross(d_b));

  const double n2 = l.head<2>().squaredNorm();
  const double n = std::sqrt(n2);
  // |d_c| = |d_w| = |sin(phi)| (rotations keep the norm).
  if (!std::isfinite(n) || n <= kDegenerate * (l.norm() + std::abs(s_phi))) return false;
  const double inv_n = 1.0 / n;
  const double ds = s_.dot(l);
  const double de = e_.dot(l);
  residual[0] = ds * inv_n;
  residual[1] = de * inv_n;
  if (!jacobians) return true;

  // dr/dl (2x3).
  const Eigen::Vector3d l12(l.x(), l.y(), 0.0);
  const double inv_n3 = inv_n * inv_n * inv_n;
  Mat23 Dl;
  Dl.row(0) = s_.transpose() * inv_n - (ds * inv_n3) * l12.transpose();
  Dl.row(1) = e_.transpose() * inv_n - (de * inv_n3) * l12.transpose();

  const Mat23 Dl_R_c_b = Dl * R_c_b;
  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>() = Dl_R_c_b * R_b_w * so3::hat(d_w);
    J.rightCols<3>() = Dl_R_c_b * (so3::hat(m_b) - so3::hat(t_b_c) * so3::hat(d_b));
  }
  if (jacobians[1]) {
    const Mat23 Dm = Dl_R_c_b * R_b_w;                                              // dr/dm_w
    const Mat23 Dd = -Dl_R_c_b * (R_b_w * so3::hat<double>(p_w_b) + so3::hat(t_b_c) * R_b_w);  // dr/dd_w
    const Mat23 DmU = Dm * U;
    const Mat23 DdU = Dd * U;
    Eigen::Map<Eigen::Matrix<double, 2, 4, Eigen::RowMajor>> J(jacobians[1]);
    // U [e1]x = [0, u3, -u2], U [e2]x = [-u3, 0, u1] (columns), so with W = D U:
    // D U [e1]x = [0, W.col(2), -W.col(1)],  D U [e2]x = [-W.col(2), 0, W.col(0)].
    J.col(0) = -s_phi * (-DdU.col(2));
    J.col(1) = -c_phi * DmU.col(2);
    J.col(2) = -c_phi * (-DmU.col(1)) - s_phi * DdU.col(0);
    J.col(3) = -s_phi * DmU.col(0) + c_phi * DdU.col(1);
  }
  if (estimate_extrinsic_ && jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J(jacobians[2]);
    J.leftCols<3>() = Dl_R_c_b * so3::hat(d_b);
    J.rightCols<3>() = Dl * so3::hat(l);
  }
  return true;
}

}  // namespace raillomer::factors
