#pragma once
// SO(3) helpers used by the manifolds and factors: hat, Exp, Log and the right Jacobians.
// Templated on the scalar so that AutoDiff reference residuals (benchmarks, tests) share them.
// Conventions (docs/CONVENTIONS.md): right perturbation R (+) dtheta = R * Exp(dtheta);
// Jr(phi) is the right Jacobian: Exp(phi + d) ~= Exp(phi) * Exp(Jr(phi) * d).
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace raillomer::so3 {

template <typename T>
Eigen::Matrix<T, 3, 3> hat(const Eigen::Matrix<T, 3, 1>& w) {
  Eigen::Matrix<T, 3, 3> m;
  m << T(0), -w.z(), w.y(), w.z(), T(0), -w.x(), -w.y(), w.x(), T(0);
  return m;
}

// Unit quaternion of the rotation vector phi (angle |phi| about phi/|phi|).
template <typename T>
Eigen::Quaternion<T> expQuat(const Eigen::Matrix<T, 3, 1>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = phi.squaredNorm();
  if (theta2 < T(1e-20)) {
    // Second-order series: keeps AutoDiff derivatives exact at zero.
    Eigen::Quaternion<T> q(T(1) - theta2 / T(8), phi.x() / T(2), phi.y() / T(2), phi.z() / T(2));
    return q;
  }
  const T theta = sqrt(theta2);
  const T half = theta / T(2);
  const T k = sin(half) / theta;
  return Eigen::Quaternion<T>(cos(half), k * phi.x(), k * phi.y(), k * phi.z());
}

template <typename T>
Eigen::Matrix<T, 3, 3> exp(const Eigen::Matrix<T, 3, 1>& phi) {
  return expQuat(phi).toRotationMatrix();
}

// Rotation vector of a unit quaternion, angle in [0, pi] (q and -q give the same result).
template <typename T>
Eigen::Matrix<T, 3, 1> logQuat(const Eigen::Quaternion<T>& q_in) {
  using std::atan2;
  using std::sqrt;
  Eigen::Quaternion<T> q = q_in;
  if (q.w() < T(0)) q.coeffs() = -q.coeffs();
  const Eigen::Matrix<T, 3, 1> v = q.vec();
  const T s2 = v.squaredNorm();
  if (s2 < T(1e-20)) {
    // theta ~ 2 s, and phi = 2 v / w to second order.
    return T(2) * v / q.w();
  }
  const T s = sqrt(s2);
  const T theta = T(2) * atan2(s, q.w());
  return (theta / s) * v;
}

template <typename T>
Eigen::Matrix<T, 3, 1> log(const Eigen::Matrix<T, 3, 3>& R) {
  return logQuat(Eigen::Quaternion<T>(R));
}

// Right Jacobian Jr(phi) = I - (1-cos t)/t^2 [phi]x + (t - sin t)/t^3 [phi]x^2.
inline Eigen::Matrix3d rightJacobian(const Eigen::Vector3d& phi) {
  const double t2 = phi.squaredNorm();
  const Eigen::Matrix3d W = hat(phi);
  if (t2 < 1e-10) return Eigen::Matrix3d::Identity() - 0.5 * W + W * W / 6.0;
  const double t = std::sqrt(t2);
  return Eigen::Matrix3d::Identity() - (1.0 - std::cos(t)) / t2 * W + (t - std::sin(t)) / (t2 * t) * W * W;
}

// Inverse right Jacobian: Jr^-1(phi) = I + 1/2 [phi]x + (1/t^2 - cot(t/2)/(2 t)) [phi]x^2
// (the cot form is the usual (1+cos t)/(2 t sin t) rewritten so that it stays finite at t = pi).
inline Eigen::Matrix3d rightJacobianInverse(const Eigen::Vector3d& phi) {
  const double t2 = phi.squaredNorm();
  const Eigen::Matrix3d W = hat(phi);
  if (t2 < 1e-10) return Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 12.0;
  const double t = std::sqrt(t2);
  return Eigen::Matrix3d::Identity() + 0.5 * W +
         (1.0 / t2 - 1.0 / (2.0 * t * std::tan(0.5 * t))) * W * W;
}

}  // namespace raillomer::so3
