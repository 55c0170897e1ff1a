#pragma once
// Least-squares alignment of two point sets, closed form (Umeyama, IEEE TPAMI 13(4), 1991):
// find s, R, t minimizing sum_i |dst_i - (s R src_i + t)|^2, R a proper rotation.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace raillomer::eval {

enum class AlignMode {
  kNone,  // identity
  kSE3,   // rotation + translation (scale fixed to 1)
  kSim3,  // rotation + translation + scale (monocular or unknown-scale estimates)
  kYaw,   // rotation about the up axis (W z) + translation: 4 DoF, for estimators that see
          // gravity (roll and pitch observable) but have no absolute heading or position
          // (LiDAR/visual-inertial without GNSS). Well determined on a straight track, where the
          // SE(3) rotation about the track direction is not.
};

struct Alignment {
  double scale = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  // True when the points are (numerically) collinear or coincident: the rotation about their
  // common direction is then not determined by the data (e.g. a straight track), although the
  // result is still a least-squares minimizer.
  bool degenerate = false;

  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * (R * p) + t; }
};

// src and dst are 3xN with N >= 3 (throws std::invalid_argument otherwise). kNone returns the
// identity. kYaw solves the planar (x, y) Procrustes problem in closed form (theta =
// atan2(sum of cross terms, sum of dot terms) of the centred points) and the translation from the
// centroids; degenerate when the horizontal spread vanishes. The reflection fix (det(U) det(V) < 0 -> flip the smallest singular direction)
// guarantees det(R) = +1.
Alignment umeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, AlignMode mode);

}  // namespace raillomer::eval
