#pragma once
// Rail-track plane factor between two LiDAR scans, paper eq. (13)-(15) (consecutive scans in the
// paper; OLIS pairs scans up to rail.plane_baseline_states apart, pipeline/olis_config.h).
//
// The track plane is detected in the LiDAR frame at scans k and k+1: m_k = (n_k, d_k) in L_k and
// m_{k+1} = (n_{k+1}, d_{k+1}) in L_{k+1}, unit normal and offset with n.x + d = 0 (the
// PlaneManifold convention). The plane of scan k is carried into L_{k+1} by
//     T_{L_{k+1} L_k} = T_l_b T_{b_{k+1} w} T_{w b_k} T_b_l        (eq. 13-14, with T_b_l)
// using the plane transform rule for T_a_b = (R, t):  n_a = R n_b,  d_a = d_b - n_a . t.
// Written out, with R_i = R_w_b_i, p_i = p_w_b_i, (R_bl, t_bl) = T_b_l:
//     m_b = R_bl n_k,   n_w = R_k m_b                       (the plane normal in B_k and W)
//     n' = R_bl^T R_{k+1}^T n_w                            (predicted normal in L_{k+1})
//     q  = p_{k+1} - p_k + (R_{k+1} - R_k) t_bl            (L_{k+1} origin minus L_k origin, in W)
//     d' = d_k + n_w . q                                    (predicted offset in L_{k+1})
// Residual (3-D): r = [ Minus_S2(n', n_{k+1}) (2, rad),  d' - d_{k+1} (1, m) ], where
//     Minus_S2(y, x) = B(x)^T Log_x(y) = (theta / s) a,   a = B(x)^T y,  s = |a|,
//     theta = atan2(s, x.y)        (B(x) = UnitVectorManifold::tangentBasis(x), fixed at construction)
// i.e. the geodesic angle between the normals expressed in the tangent plane of the measured
// normal (never acos: atan2 keeps full precision at small angles).
//
// Variants (same class, chosen by the constructor):
//     "rail_plane"           blocks {x_k, x_{k+1}}          T_b_l fixed
//     "rail_plane_extrinsic" blocks {x_k, x_{k+1}, T_b_l}   T_b_l estimated (pose block 7/6)
//
// Departure from the paper, and why: eq. (15) subtracts 4-vectors [n; d], a 4-D residual for a
// 3-DoF quantity. Because both normals are unit, the difference n_{k+1} - n' is to first order
// orthogonal to n_{k+1}: one of its three components carries no information, so the residual's
// Jacobian is rank-deficient and a 4x4 noise model cannot be a proper density; the chord
// |n_{k+1} - n'| is also only an approximation of the angle. We use the minimal 3-D residual
// above (two geodesic angles on S^2 and the offset difference), full rank, whose whitening
// takes one angular sigma (rad) and one offset sigma (m).
// Both planes are also canonicalized at construction to d >= 0 (flip (n, d) -> (-n, -d), the
// same plane): the normal then points from the plane towards the LiDAR, so the two detections
// are consistently oriented and the S^2 Log stays far from its antipodal singularity. A track
// plane is always well away from the LiDAR origin (mounting height), so d = 0 does not occur.
//
// Jacobians (right perturbation R (+) d = R Exp(d), tangent [dp, dtheta]; c = x.y):
//   Residual w.r.t. the predicted normal y = n':
//     dr_n/dy = [ (theta/s) I + h a a^T ] B^T - a x^T / (s^2 + c^2),
//     h = (s dtheta/ds - theta) / s^3, dtheta/ds = c / (s^2 + c^2)     (h a a^T -> 0 as s -> 0)
//   Predicted normal (R_k Exp(e) m_b ~ R_k m_b - R_k [m_b]x e;  (R_{k+1} Exp(e))^T = Exp(-e) R_{k+1}^T):
//     dy/ddtheta_k     = -R_bl^T R_{k+1}^T R_k [m_b]x
//     dy/ddtheta_{k+1} =  R_bl^T [R_{k+1}^T n_w]x
//     dy/ddtheta_bl    =  [y]x - A [n_k]x,     A = R_bl^T R_{k+1}^T R_k R_bl
//     dy/ddp_*          = 0
//   Predicted offset:
//     dd'/ddp_k = -n_w^T         dd'/ddtheta_k     = -q^T R_k [m_b]x + n_w^T R_k [t_bl]x
//     dd'/ddp_{k+1} = n_w^T      dd'/ddtheta_{k+1} = -n_w^T R_{k+1} [t_bl]x
//     dd'/ddt_bl = n_w^T (R_{k+1} - R_k)   dd'/ddtheta_bl = -q^T R_k R_bl [n_k]x
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "raillomer/graph/factor.h"

namespace raillomer::factors {

class RailPlaneFactor final : public Factor {
 public:
  // Extrinsic fixed. n_k_l / n_k1_l need not be unit (normalized here); throws
  // std::invalid_argument if a normal is zero or not finite.
  RailPlaneFactor(Key pose_k, Key pose_k1, const Eigen::Vector3d& n_k_l, double d_k_l, const Eigen::Vector3d& n_k1_l,
                  double d_k1_l, const Eigen::Isometry3d& T_b_l, NoiseModelPtr noise,
                  RobustKernelPtr robust = nullptr);
  // Extrinsic estimated: block 2 is the pose block T_b_l.
  RailPlaneFactor(Key pose_k, Key pose_k1, Key extrinsic, const Eigen::Vector3d& n_k_l, double d_k_l,
                  const Eigen::Vector3d& n_k1_l, double d_k1_l, NoiseModelPtr noise,
                  RobustKernelPtr robust = nullptr);

  std::string name() const override { return estimates_extrinsic_ ? "rail_plane_extrinsic" : "rail_plane"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override;

  bool estimatesExtrinsic() const { return estimates_extrinsic_; }
  // The fixed T_b_l (variant 1; identity when the extrinsic is estimated).
  Eigen::Isometry3d fixedExtrinsic() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R_b_l_;
    T.translation() = t_b_l_;
    return T;
  }
  // Canonicalized planes (unit normal, d >= 0).
  const Eigen::Vector3d& normalK() const { return n_k_; }
  double offsetK() const { return d_k_; }
  const Eigen::Vector3d& normalK1() const { return n_m_; }
  double offsetK1() const { return d_m_; }

  // The plane transform rule used above, exposed for frontends and tests: plane (n_b, d_b) in
  // frame b expressed in frame a, with T_a_b.
  static void transformPlane(const Eigen::Isometry3d& T_a_b, const Eigen::Vector3d& n_b, double d_b,
                             Eigen::Vector3d* n_a, double* d_a);

 private:
  void init(const Eigen::Vector3d& n_k, double d_k, const Eigen::Vector3d& n_k1, double d_k1);
  bool estimates_extrinsic_;
  Eigen::Vector3d n_k_;
  double d_k_ = 0.0;
  Eigen::Vector3d n_m_;  // measured plane at k+1
  double d_m_ = 0.0;
  Eigen::Matrix<double, 2, 3> Bt_;  // tangent basis of n_m_, transposed
  Eigen::Matrix3d R_b_l_;           // fixed extrinsic (variant 1)
  Eigen::Vector3d t_b_l_;
};

// The plane of scan k carried along a curve to scan k+1 (OLIS rail.plane_along_curve).
// Eq. (15) holds the track to one plane over the pair. A canted curve is not one plane: its
// surface is invariant under a screw about W's vertical (the heading change, with the grade's
// climb). Held as one plane, scan k's plane seen from k+1 is off by dpsi * sin(cant) in angle,
// along the track: 2.7 mrad over 15 m of a 450 m curve with 120 mm cant, against a pair's 5.7
// mrad sigma (0.4 mrad over the paper's one frame). In offset it is off by sin(cant) times how
// far the LiDAR at k+1 is across the track's tangent where scan k's plane was fitted: up to
// (L^2 / 2 R) sin(cant), 21 mm there, less the lever of the rails' centroid ahead of the LiDAR.
// This returns scan k's plane, in L_k, moved by that screw, so that RailPlaneFactor's transport
// of it as a fixed plane predicts the screw's plane at k+1:
//   n_w = R_k R_bl n_k,  n' = Rz(dpsi) n_w,  dpsi = heading change of forward_b from k to k+1,
//   o_* = p_* + R_* t_bl (the LiDAR),  c = horizontal part of o_{k+1} - o_k,  l = |c|,
//   t = Rz(-dpsi/2) c / l (the LiDAR's direction of travel at k: a chord bisects the tangents),
//   s = l (dpsi/2) / sin(dpsi/2) (the arc),
//   h = -(s n_w.t + dpsi n_w.(z x (x_t - o_k))) / n_w.z  (the track's climb: the screw's motion
//       at x_t, the rails' centroid in W, lies in the plane; the second term is x_t's lever),
//   n_k' = R_bl^T R_k^T n',  d_k' = d_k - n'.c - n'_z h.
// Exact on a helicoid track (constant radius, cant and grade) whatever the poses' roll and
// pitch against it, and scan k's own plane when dpsi = 0 (a straight of any grade and cant).
// Evaluated once, at the poses' estimates when the factor is made: it depends on the heading
// change and the horizontal travel, never on the climb the factor measures. n_k need not be
// unit; (n_k, d_k) is canonicalized to d_k >= 0 first, as the factor does.
struct LidarPlane {
  Eigen::Vector3d n_l;
  double d_l = 0.0;
};
LidarPlane carryPlaneAlongCurve(const Eigen::Vector3d& n_k_l, double d_k_l, const Eigen::Vector3d& x_t_l,
                                const Eigen::Isometry3d& T_w_bk, const Eigen::Isometry3d& T_w_bk1,
                                const Eigen::Isometry3d& T_b_l, const Eigen::Vector3d& forward_b);

}  // namespace raillomer::factors
