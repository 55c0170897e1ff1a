#pragma once
// The navigation state of one window state i (paper eq. 1) as blocks of a SlidingWindow:
// X(i) = T_w_b (pose 7/6), V(i) = v_w, B(i) = [b_a, b_g], and with the odometer C(i) = scale c.
// Shared by the inertial/GNSS estimator and OLIS (private to pipeline/).
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/key.h"
#include "raillomer/graph/manifold.h"
#include "raillomer/graph/sliding_window.h"
#include "raillomer/graph/values.h"

namespace raillomer::pipeline::detail {

struct NavState {
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();  // m/s^2
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();   // rad/s
  double odom_scale = 1.0;                               // 1 when there is no C(i)
};

// Adds the blocks of state i (C(i) only with_scale) and groups them as window state i.
inline void addNavState(SlidingWindow& window, std::uint64_t i, const Eigen::Isometry3d& T_w_b,
                        const Eigen::Vector3d& v_w, const Eigen::Matrix<double, 6, 1>& bias, double scale,
                        bool with_scale) {
  window.addVariable(X(i), poseToAmbient(T_w_b), manifolds::pose());
  window.addVariable(V(i), v_w, manifolds::vector(3));
  window.addVariable(B(i), bias, manifolds::vector(6));
  std::vector<Key> keys{X(i), V(i), B(i)};
  if (with_scale) {
    window.addVariable(C(i), Eigen::VectorXd::Constant(1, scale), manifolds::vector(1));
    keys.push_back(C(i));
  }
  window.addState(i, keys);
}

inline NavState readNavState(const Values& values, std::uint64_t i, bool with_scale) {
  NavState s;
  s.T_w_b = values.pose(X(i));
  s.v_w = values.vector(V(i));
  const Eigen::VectorXd b = values.vector(B(i));
  s.accel_bias = b.head<3>();
  s.gyro_bias = b.tail<3>();
  s.odom_scale = with_scale ? values.vector(C(i))[0] : 1.0;
  return s;
}

}  // namespace raillomer::pipeline::detail
