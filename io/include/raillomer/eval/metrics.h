#pragma once
// Trajectory accuracy: absolute trajectory error (ATE) after alignment and KITTI-style relative
// pose error (RPE) over travelled distance.
#include <string>
#include <vector>

#include "raillomer/eval/alignment.h"
#include "raillomer/eval/association.h"
#include "raillomer/io/tum.h"

namespace raillomer::eval {

struct ErrorStats {
  double rmse = 0.0, mean = 0.0, median = 0.0, max = 0.0;
};
ErrorStats computeStats(std::vector<double> values);  // throws std::invalid_argument when empty

struct AteResult {
  Association association;
  Alignment alignment;          // maps estimate positions onto ground truth
  ErrorStats translation_m;     // |p_gt - align(p_est)|
  ErrorStats rotation_deg;      // angle of R_gt^T (R_align R_est)
  // The same position error split along the ground-truth frame's z axis (up in W, ENU) and
  // across it: per pair translation^2 = vertical^2 + horizontal^2, so the RMSEs add in squares.
  ErrorStats vertical_m;        // |z of (p_gt - align(p_est))|
  ErrorStats horizontal_m;      // |xy of (p_gt - align(p_est))|
  std::vector<double> translation_errors_m;  // per pair, in pair order
  std::vector<double> distance_m;            // ground-truth path length from the first pair
  std::vector<io::StampedPose> aligned_estimate;  // associated estimate poses after alignment
  std::vector<io::StampedPose> matched_groundtruth;
};

// Associates, aligns (mode) on the matched positions and computes the errors.
AteResult computeAte(const std::vector<io::StampedPose>& estimate, const std::vector<io::StampedPose>& groundtruth,
                     AlignMode mode, const AssociationOptions& association = {});

struct RpeResult {
  double delta_m = 0.0;       // segment length asked for
  std::size_t segments = 0;   // number of segments evaluated
  // KITTI odometry metric: per segment from pose i to the first pose j with ground-truth path
  // length >= delta_m, E = (T_gt_i^-1 T_gt_j)^-1 (T_est_i^-1 T_est_j); translation error
  // |t(E)| / delta_m in percent, rotation error angle(E) / delta_m in deg per 100 m.
  ErrorStats translation_percent;
  ErrorStats rotation_deg_per_100m;
  // The roll/pitch part of angle(E): the angle by which E's rotation turns the ground truth's up
  // direction (W's z seen from the ground-truth pose j), in deg per 100 m. A heading drift alone
  // leaves it 0; a relative constraint on the attitude (the rail plane between frames) shows here
  // whether or not it can hold the absolute tilt.
  ErrorStats tilt_deg_per_100m;
  // The up component of t(E), seen in W (R_gt_j t(E) = R_gt_i (d_est - d_gt), the segment's
  // displacement error in W with the estimate's attitude at i replaced by the truth's), over
  // delta_m, in percent. A steady attitude error (the pitch/accelerometer-bias pair) cancels
  // here, unlike in the ATE's vertical; what is left is the climb that the frame-to-frame
  // constraints (the odometer's vertical constraint, the rail plane) act on.
  ErrorStats vertical_percent;
};

// RPE on the matched, aligned poses of an ATE result (alignment does not change relative
// poses for SE(3); for Sim(3) it corrects the scale first). Starts a segment at every matched
// pose. Throws EvaluationError when the ground truth is shorter than delta_m.
RpeResult computeRpe(const AteResult& ate, double delta_m);

}  // namespace raillomer::eval
