#pragma once
// Heading (yaw) of a body axis in W against a reference angle (1-D, block: pose x_i):
//     d = R_w_b a_b,      r = wrap(atan2(d_y, d_x) - psi_ref)       (rad, in (-pi, pi])
// a_b is a body axis (for a rail vehicle: the track's forward axis, R_b_o e_x), psi_ref the
// reference heading of that axis, counter-clockwise from W's x axis about its z axis (up).
// Only the horizontal projection of d enters, so roll about a_b and the pitch of a_b leave the
// residual unchanged.
//
// Not a residual of the paper. OLIS uses it as a straight-track constraint: along a straight
// the track's heading does not change, so every state on it carries the heading of the state
// at which the straight was recognised (pipeline/straight_track.h). That turns the yaw
// gyroscope bias, which otherwise only the LiDAR's yaw against a drifting local map observes,
// into an observed quantity wherever the line is straight.
//
// Jacobians (right perturbation R (+) dtheta = R Exp(dtheta), tangent [dp, dtheta]):
//     dd/ddtheta = -R_w_b [a_b]x                                   (R Exp(e) a ~ R a + R [e]x a)
//     dr/dd      = [-d_y, d_x, 0] / (d_x^2 + d_y^2)                (derivative of atan2)
//     dr/ddp = 0,  dr/ddtheta = dr/dd dd/ddtheta
// Undefined where a_b points straight up or down in W (d_x = d_y = 0): evaluate() returns
// false there (the solver then rejects the step), far from any state of a vehicle on rails.
#include <Eigen/Core>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class HeadingFactor final : public Factor {
 public:
  // a_b need not be unit (normalized here); throws std::invalid_argument if it is zero, not
  // finite, or psi_ref is not finite.
  HeadingFactor(Key pose, const Eigen::Vector3d& a_b, double psi_ref_rad, NoiseModelPtr noise,
                RobustKernelPtr robust = nullptr);
  std::string name() const override { return "heading"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  const Eigen::Vector3d& axis() const { return a_b_; }
  double reference() const { return psi_ref_; }

 private:
  Eigen::Vector3d a_b_;
  double psi_ref_;
};

// Heading of the body axis a_b in W for the rotation R_w_b: atan2(d_y, d_x), d = R_w_b a_b
// (rad, (-pi, pi]). The quantity HeadingFactor compares.
double headingOf(const Eigen::Matrix3d& R_w_b, const Eigen::Vector3d& a_b);

// x - y wrapped to (-pi, pi].
double angleDifference(double x, double y);

}  // namespace raillomer::factors
