#pragma once
// Association of an estimated trajectory with a ground truth by timestamp.
#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "raillomer/io/tum.h"

namespace raillomer::eval {

// Errors of an evaluation that cannot be done (too few matches, gnuplot missing, ...).
class EvaluationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct AssociationOptions {
  // Largest |t_est - t_gt| accepted for a pair, s. 0.01 s is half a 50 Hz ground-truth period
  // and far below a 1 Hz estimate period (the TUM benchmark's associate.py uses 0.02 s).
  double max_time_difference_s = 0.01;
  // Fewest pairs accepted: Umeyama needs 3 non-collinear points; 10 leaves some redundancy so
  // that an ATE is not computed on an accidental handful of matches.
  std::size_t min_matches = 10;
};

struct Association {
  // (index in estimate, index in ground truth), increasing in both, each index used once.
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  std::size_t estimate_poses = 0;
  std::size_t groundtruth_poses = 0;
  double max_abs_dt_s = 0.0;  // largest |t_est - t_gt| among the pairs
};

// For every estimated pose, the nearest ground-truth pose in time, kept when within
// max_time_difference_s; when several estimates pick the same ground-truth pose, the closest
// in time wins. Both inputs must be sorted by time (readTum guarantees it). Throws
// EvaluationError, with the counts and a hint, when fewer than min_matches pairs remain.
Association associate(const std::vector<io::StampedPose>& estimate, const std::vector<io::StampedPose>& groundtruth,
                      const AssociationOptions& options = {});

}  // namespace raillomer::eval
