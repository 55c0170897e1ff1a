#include "raillomer/eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "raillomer/io/text_format.h"

namespace raillomer::eval {

namespace {
constexpr double kRadToDeg = 180.0 / M_PI;

double angleRad(const Eigen::Quaterniond& q) {
  return 2.0 * std::atan2(q.vec().norm(), std::fabs(q.w()));
}

Eigen::Isometry3d toIso(const io::StampedPose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = p.q.toRotationMatrix();
  T.translation() = p.p;
  return T;
}
}  // namespace

ErrorStats computeStats(std::vector<double> v) {
  if (v.empty()) throw std::invalid_argument("computeStats: no values");
  ErrorStats s;
  double sum = 0, sum_sq = 0;
  for (double x : v) {
    sum += x;
    sum_sq += x * x;
    s.max = std::max(s.max, x);
  }
  const double n = static_cast<double>(v.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(mid), v.end());
  s.median = v[mid];
  if (v.size() % 2 == 0) s.median = 0.5 * (s.median + *std::max_element(v.begin(), v.begin() + static_cast<long>(mid)));
  return s;
}

AteResult computeAte(const std::vector<io::StampedPose>& est, const std::vector<io::StampedPose>& gt, AlignMode mode,
                     const AssociationOptions& options) {
  AteResult r;
  r.association = associate(est, gt, options);
  const auto& pairs = r.association.pairs;
  const Eigen::Index n = static_cast<Eigen::Index>(pairs.size());
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    src.col(k) = est[pairs[static_cast<std::size_t>(k)].first].p;
    dst.col(k) = gt[pairs[static_cast<std::size_t>(k)].second].p;
  }
  r.alignment = umeyama(src, dst, mode);
  const Eigen::Quaterniond q_align(r.alignment.R);
  std::vector<double> rot_deg, vertical, horizontal;
  double dist = 0.0;
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto& e = est[pairs[static_cast<std::size_t>(k)].first];
    const auto& g = gt[pairs[static_cast<std::size_t>(k)].second];
    io::StampedPose a;
    a.t = e.t;
    a.p = r.alignment.apply(e.p);
    a.q = (q_align * e.q).normalized();
    const Eigen::Vector3d err = g.p - a.p;
    r.translation_errors_m.push_back(err.norm());
    vertical.push_back(std::fabs(err.z()));
    horizontal.push_back(err.head<2>().norm());
    rot_deg.push_back(angleRad(g.q.conjugate() * a.q) * kRadToDeg);
    if (k > 0) dist += (g.p - r.matched_groundtruth.back().p).norm();
    r.distance_m.push_back(dist);
    r.aligned_estimate.push_back(a);
    r.matched_groundtruth.push_back(g);
  }
  r.translation_m = computeStats(r.translation_errors_m);
  r.rotation_deg = computeStats(rot_deg);
  r.vertical_m = computeStats(vertical);
  r.horizontal_m = computeStats(horizontal);
  return r;
}

RpeResult computeRpe(const AteResult& ate, double delta_m) {
  if (!(delta_m > 0)) throw std::invalid_argument("computeRpe: delta must be > 0 m");
  RpeResult r;
  r.delta_m = delta_m;
  const auto& gt = ate.matched_groundtruth;
  const auto& est = ate.aligned_estimate;
  const auto& dist = ate.distance_m;
  std::vector<double> t_err, r_err, tilt_err, vert_err;
  std::size_t j = 0;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    j = std::max(j, i);
    while (j < gt.size() && dist[j] - dist[i] < delta_m) ++j;
    if (j == gt.size()) break;
    const Eigen::Isometry3d d_gt = toIso(gt[i]).inverse() * toIso(gt[j]);
    const Eigen::Isometry3d d_est = toIso(est[i]).inverse() * toIso(est[j]);
    const Eigen::Isometry3d E = d_gt.inverse() * d_est;
    t_err.push_back(E.translation().norm() / delta_m * 100.0);
    r_err.push_back(angleRad(Eigen::Quaterniond(E.linear())) * kRadToDeg / delta_m * 100.0);
    // E is expressed in the ground-truth frame of pose j, where W's up is R_gt_j^T z.
    const Eigen::Vector3d up = gt[j].q.conjugate() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d up_e = E.linear() * up;
    tilt_err.push_back(std::atan2(up.cross(up_e).norm(), up.dot(up_e)) * kRadToDeg / delta_m * 100.0);
    // R_gt_j t(E) is the segment's displacement error in W; its up component is up . t(E).
    vert_err.push_back(std::fabs(up.dot(E.translation())) / delta_m * 100.0);
  }
  if (t_err.empty())
    throw EvaluationError("RPE over " + io::formatDouble(delta_m) + " m: the matched ground truth is only " +
                          io::formatDouble(dist.empty() ? 0.0 : dist.back()) + " m long; use a shorter --rpe-delta");
  r.segments = t_err.size();
  r.translation_percent = computeStats(t_err);
  r.rotation_deg_per_100m = computeStats(r_err);
  r.tilt_deg_per_100m = computeStats(tilt_err);
  r.vertical_percent = computeStats(vert_err);
  return r;
}

}  // namespace raillomer::eval
