#pragma once
// AutoDiff reference functors for the vision factors (visual_point, depth_prior, visual_line,
// vanishing_point): the same residuals as the analytic factors, written as templated functors
// over the same AMBIENT parameter blocks (pose [p, q_xyzw], line [q_U, phi], unit [3], rho [1])
// for ceres::AutoDiffCostFunction. benchmarks/bench_vision_factors.cc times both; the factor
// tests check functor residual == analytic residual so that the comparison is between equals.
// Fixed extrinsic only (the variant the benchmark times). Header-only, Ceres-free: T is double
// or ceres::Jet, found through ADL for sqrt/cos/sin.
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/manifold.h"

namespace raillomer::bench {

// Rotation matrix of a stored [x y z w] quaternion (no normalization, as the analytic factors).
template <typename T>
Eigen::Matrix<T, 3, 3> rotationOf(const T* q_xyzw) {
  return Eigen::Map<const Eigen::Quaternion<T>>(q_xyzw).toRotationMatrix();
}

struct VisualPointAutoDiff {
  VisualPointAutoDiff(const Eigen::Vector2d& uv_anchor, const Eigen::Vector2d& uv_observer,
                      const Eigen::Isometry3d& T_b_c, double min_cos_off_axis)
      : u_a(uv_anchor.x(), uv_anchor.y(), 1.0),
        z_j(uv_observer),
        R_b_c(T_b_c.rotation()),
        t_b_c(T_b_c.translation()),
        c(min_cos_off_axis) {}

  template <typename T>
  bool operator()(const T* x_a, const T* x_j, const T* rho_p, T* r) const {
    using std::sqrt;
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const T rho = rho_p[0];
    const Eigen::Map<const Vec3> p_w_a(x_a);
    const Eigen::Map<const Vec3> p_w_j(x_j);
    const Vec3 t = t_b_c.cast<T>();
    const Vec3 g_ba = R_b_c.cast<T>() * u_a.cast<T>() + rho * t;
    const Vec3 g_w = rotationOf(x_a + 3) * g_ba + rho * (p_w_a - p_w_j);
    const Vec3 h = R_b_c.transpose().cast<T>() * (rotationOf(x_j + 3).transpose() * g_w - rho * t);
    const T z_min = T(c) * sqrt(h.squaredNorm());
    const T z = h.z() >= z_min ? h.z() : z_min;
    r[0] = h.x() / z - T(z_j.x());
    r[1] = h.y() / z - T(z_j.y());
    return true;
  }

  Eigen::Vector3d u_a;
  Eigen::Vector2d z_j;
  Eigen::Matrix3d R_b_c;
  Eigen::Vector3d t_b_c;
  double c;
};

struct DepthPriorAutoDiff {
  explicit DepthPriorAutoDiff(double depth_m) : inv_depth(1.0 / depth_m) {}
  template <typename T>
  bool operator()(const T* rho, T* r) const {
    r[0] = rho[0] - T(inv_depth);
    return true;
  }
  double inv_depth;
};

struct VisualLineAutoDiff {
  VisualLineAutoDiff(const Eigen::Vector2d& s_uv, const Eigen::Vector2d& e_uv, const Eigen::Isometry3d& T_b_c)
      : s(s_uv.x(), s_uv.y(), 1.0), e(e_uv.x(), e_uv.y(), 1.0), R_b_c(T_b_c.rotation()), t_b_c(T_b_c.translation()) {}

  template <typename T>
  bool operator()(const T* x, const T* line, T* r) const {
    using std::cos;
    using std::sin;
    using std::sqrt;
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Matrix<T, 3, 3> U = rotationOf(line);
    const Vec3 m_w = cos(line[4]) * U.col(0);
    const Vec3 d_w = sin(line[4]) * U.col(1);
    const Eigen::Map<const Vec3> p_w_b(x);
    const Eigen::Matrix<T, 3, 3> R_b_w = rotationOf(x + 3).transpose();
    const Vec3 m_b = R_b_w * (m_w - p_w_b.cross(d_w));
    const Vec3 d_b = R_b_w * d_w;
    const Vec3 l = R_b_c.transpose().cast<T>() * (m_b - t_b_c.cast<T>().cross(d_b));
    const T n = sqrt(l.x() * l.x() + l.y() * l.y());
    r[0] = s.cast<T>().dot(l) / n;
    r[1] = e.cast<T>().dot(l) / n;
    return true;
  }

  Eigen::Vector3d s;
  Eigen::Vector3d e;
  Eigen::Matrix3d R_b_c;
  Eigen::Vector3d t_b_c;
};

struct VanishingPointAutoDiff {
  VanishingPointAutoDiff(const Eigen::Vector3d& n_c_in, const Eigen::Isometry3d& T_b_c)
      : n_c(n_c_in.normalized()),
        B(UnitVectorManifold::tangentBasis(n_c)),
        R_c_b(T_b_c.rotation().transpose()) {}

  template <typename T>
  bool operator()(const T* x, const T* n_w, T* r) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Vec3 y = R_c_b.cast<T>() * (rotationOf(x + 3).transpose() * Eigen::Map<const Vec3>(n_w));
    const T s = n_c.cast<T>().dot(y) >= T(0) ? T(1) : T(-1);
    const Eigen::Matrix<T, 2, 1> res = s * (B.transpose().cast<T>() * n_c.cast<T>().cross(y));
    r[0] = res[0];
    r[1] = res[1];
    return true;
  }

  Eigen::Vector3d n_c;
  Eigen::Matrix<double, 3, 2> B;
  Eigen::Matrix3d R_c_b;
};

}  // namespace raillomer::bench
