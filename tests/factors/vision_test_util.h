#pragma once
// Shared helpers of the vision factor tests: random vectors and rotations, poses, and a
// forward-looking camera mounting.
#include <random>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/so3.h"

namespace raillomer::test {

inline Eigen::Vector3d randn3(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(rng), n(rng), n(rng));
}

inline double uniform(std::mt19937_64& rng, double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(rng);
}

// Uniformly random rotation angle in [0, max_angle] about a random axis.
inline Eigen::Matrix3d randomRotation(std::mt19937_64& rng, double max_angle) {
  const Eigen::Vector3d axis = randn3(rng).normalized();
  return raillomer::so3::exp<double>(Eigen::Vector3d(uniform(rng, 0.0, max_angle) * axis));
}

inline Eigen::Isometry3d makePose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

// A forward-looking camera on a vehicle (B: x forward, y left, z up; C: x right, y down,
// z forward): the columns of R_b_c are C's axes in B, tilted down by pitch_rad.
inline Eigen::Matrix3d forwardCamera(double pitch_rad) {
  Eigen::Matrix3d R_b_c;
  R_b_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return R_b_c * raillomer::so3::exp<double>(Eigen::Vector3d(-pitch_rad, 0.0, 0.0));
}

}  // namespace raillomer::test
