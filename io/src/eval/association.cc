#include "raillomer/eval/association.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "raillomer/io/text_format.h"

namespace raillomer::eval {

Association associate(const std::vector<io::StampedPose>& est, const std::vector<io::StampedPose>& gt,
                      const AssociationOptions& options) {
  Association a;
  a.estimate_poses = est.size();
  a.groundtruth_poses = gt.size();
  // best[j]: the estimate closest in time to ground-truth pose j among those choosing j.
  std::vector<std::size_t> chosen_by(gt.size(), std::numeric_limits<std::size_t>::max());
  std::vector<double> chosen_dt(gt.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < est.size(); ++i) {
    const double t = est[i].t;
    const auto it = std::lower_bound(gt.begin(), gt.end(), t, [](const io::StampedPose& p, double x) { return p.t < x; });
    std::size_t best = gt.size();
    double best_dt = std::numeric_limits<double>::infinity();
    for (auto c : {it, it == gt.begin() ? gt.end() : it - 1}) {
      if (c == gt.end()) continue;
      const double dt = std::fabs(c->t - t);
      if (dt < best_dt) {
        best_dt = dt;
        best = static_cast<std::size_t>(c - gt.begin());
      }
    }
    if (best == gt.size() || best_dt > options.max_time_difference_s) continue;
    if (best_dt < chosen_dt[best]) {
      chosen_dt[best] = best_dt;
      chosen_by[best] = i;
    }
  }
  for (std::size_t j = 0; j < gt.size(); ++j) {
    if (chosen_by[j] == std::numeric_limits<std::size_t>::max()) continue;
    a.pairs.emplace_back(chosen_by[j], j);
    a.max_abs_dt_s = std::max(a.max_abs_dt_s, chosen_dt[j]);
  }
  if (a.pairs.size() < options.min_matches) {
    std::string hint;
    if (!est.empty() && !gt.empty())
      hint = " (estimate spans " + io::formatDouble(est.front().t) + " to " + io::formatDouble(est.back().t) +
             " s, ground truth " + io::formatDouble(gt.front().t) + " to " + io::formatDouble(gt.back().t) +
             " s: check that both use the same clock, or raise the maximum time difference)";
    throw EvaluationError("only " + std::to_string(a.pairs.size()) + " of " + std::to_string(est.size()) +
                          " estimated poses matched a ground-truth pose within " +
                          io::formatDouble(options.max_time_difference_s) + " s; at least " +
                          std::to_string(options.min_matches) + " are needed" + hint);
  }
  return a;
}

}  // namespace raillomer::eval
