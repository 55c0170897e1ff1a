#pragma once
// Shared helpers of the LiDAR and rail-plane factor tests: random poses and vectors, the paper-
// like LiDAR mounting, and a world point seen in L.
#include <random>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/so3.h"

namespace raillomer::test {

inline Eigen::Isometry3d randomPose(std::mt19937_64& rng, double rot_sigma_rad, double trans_sigma_m) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = raillomer::so3::exp<double>(rot_sigma_rad * Eigen::Vector3d(n(rng), n(rng), n(rng)));
  T.translation() = trans_sigma_m * Eigen::Vector3d(n(rng), n(rng), n(rng));
  return T;
}

inline Eigen::Vector3d randomVec(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  return Eigen::Vector3d(n(rng), n(rng), n(rng));
}

// A rig like the paper's: LiDAR 1.5 m forward, 0.8 m up of the IMU, rotated by a few degrees.
inline Eigen::Isometry3d rigExtrinsic() {
  Eigen::Isometry3d T_b_l = Eigen::Isometry3d::Identity();
  T_b_l.linear() = raillomer::so3::exp<double>(Eigen::Vector3d(0.02, -0.05, 0.1));
  T_b_l.translation() = Eigen::Vector3d(1.5, 0.0, 0.8);
  return T_b_l;
}

// A world point p_w seen in L from pose T_w_b with extrinsic T_b_l.
inline Eigen::Vector3d pointInL(const Eigen::Isometry3d& T_w_b, const Eigen::Isometry3d& T_b_l,
                                const Eigen::Vector3d& p_w) {
  return (T_w_b * T_b_l).inverse() * p_w;
}

}  // namespace raillomer::test
