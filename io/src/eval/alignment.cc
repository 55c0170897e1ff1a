#include "raillomer/eval/alignment.h"

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>

namespace raillomer::eval {

namespace {
// Relative singular-value threshold below which the cross-covariance counts as rank deficient:
// far above the ~1e-16 rounding of the SVD, far below any real spread of a trajectory.
constexpr double kRankTolerance = 1e-12;
}  // namespace

Alignment umeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, AlignMode mode) {
  if (src.cols() != dst.cols()) throw std::invalid_argument("umeyama: point sets differ in size");
  Alignment a;
  if (mode == AlignMode::kNone) return a;
  const Eigen::Index n = src.cols();
  if (n < 3) throw std::invalid_argument("umeyama: at least 3 point pairs are needed");
  const Eigen::Vector3d mu_src = src.rowwise().mean();
  const Eigen::Vector3d mu_dst = dst.rowwise().mean();
  const Eigen::Matrix3Xd s = src.colwise() - mu_src;
  const Eigen::Matrix3Xd d = dst.colwise() - mu_dst;
  if (mode == AlignMode::kYaw) {
    // Minimize sum |d_i - Rz(theta) s_i|^2: only the horizontal components depend on theta.
    double dot = 0.0, cross = 0.0, spread = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      dot += s(0, i) * d(0, i) + s(1, i) * d(1, i);
      cross += s(0, i) * d(1, i) - s(1, i) * d(0, i);
      spread += s(0, i) * s(0, i) + s(1, i) * s(1, i);
    }
    a.degenerate = !(std::hypot(dot, cross) > kRankTolerance * spread) || !(spread > 0.0);
    a.R = Eigen::AngleAxisd(std::atan2(cross, dot), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    a.t = mu_dst - a.R * mu_src;
    return a;
  }
  const double var_src = s.squaredNorm() / static_cast<double>(n);  // sigma_x^2 (Umeyama eq. 36)
  const Eigen::Matrix3d sigma = d * s.transpose() / static_cast<double>(n);  // Sigma_xy (eq. 38)
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  a.degenerate = !(sv(1) > kRankTolerance * sv(0));
  // Reflection fix (eq. 39/43): S = diag(1, 1, -1) when det(U) det(V) < 0.
  Eigen::Vector3d S = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2) = -1.0;
  a.R = svd.matrixU() * S.asDiagonal() * svd.matrixV().transpose();
  if (mode == AlignMode::kSim3) {
    if (!(var_src > 0)) throw std::invalid_argument("umeyama: source points coincide; the scale is undetermined");
    a.scale = sv.dot(S) / var_src;  // eq. 42: c = tr(D S) / sigma_x^2
  }
  a.t = mu_dst - a.scale * a.R * mu_src;  // eq. 41
  return a;
}

}  // namespace raillomer::eval
