#pragma once
// Cross level of the rail-track plane against a reference (1-D, block: pose x_i):
//     c = e_z . (R_w_b l_b)        r = c - c_ref
// l_b is the lateral axis of the detected rail plane, in B: the unit vector in the plane,
// across the rails (rail::RailDetection: l = unit(n x t), n the plane normal, t the rails'
// direction, both in L, then rotated by R_b_l). c is the sine of the plane's roll about the
// track axis in W, i.e. the height difference of the two rails over their distance; c_ref the
// same for the reference (0: level track; a known cant h gives h / rail distance).
//
// Not a residual of the paper. OLIS uses it on recognised straights (pipeline/straight_track.h):
// a railway straight is laid without cant (superelevation is built only in curves and their
// transitions), so there the rails' plane is level across the track to within the cross-level
// tolerance, and the plane the LiDAR sees gives the roll of the LiDAR in W absolutely. The
// rail-plane factor of eq. (15) relates consecutive frames only and cannot do that: the roll it
// constrains is relative, and what an IMU alone cannot tell from its lateral accelerometer bias.
//
// Jacobians (right perturbation R (+) dtheta = R Exp(dtheta), tangent [dp, dtheta]):
//     R Exp(e) l ~ R l + R [e]x l = R l - R [l]x e
//     dr/ddp = 0,   dr/ddtheta = -e_z^T R_w_b [l_b]x
// Defined everywhere (no singularity): a smooth function of the rotation.
#include <Eigen/Core>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class CrossLevelFactor final : public Factor {
 public:
  // l_b need not be unit (normalized here); throws std::invalid_argument if it is zero or not
  // finite, or if c_ref is not finite or |c_ref| >= 1.
  CrossLevelFactor(Key pose, const Eigen::Vector3d& l_b, double c_ref, NoiseModelPtr noise,
                   RobustKernelPtr robust = nullptr);
  std::string name() const override { return "cross_level"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  const Eigen::Vector3d& lateralAxis() const { return l_b_; }
  double reference() const { return c_ref_; }

 private:
  Eigen::Vector3d l_b_;
  double c_ref_;
};

// The lateral axis of a plane (unit normal n) across a direction t lying near it: unit(n x t).
// With n pointing up and t forward it points left. Throws std::invalid_argument when n and t are
// parallel or not finite.
Eigen::Vector3d planeLateralAxis(const Eigen::Vector3d& n, const Eigen::Vector3d& t);

// c of the factor for the rotation R_w_b: e_z . (R_w_b l_b), l_b normalized.
double crossLevelOf(const Eigen::Matrix3d& R_w_b, const Eigen::Vector3d& l_b);

}  // namespace raillomer::factors
