#include "raillomer/lidar/degeneracy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "raillomer/graph/errors.h"
#include "raillomer/graph/factor.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"

namespace raillomer::lidar {

void DegeneracyConfig::validate(const std::string& source, const std::string& p) const {
  if (!(std::isfinite(min_relative_eigenvalue) && min_relative_eigenvalue >= 0.0 && min_relative_eigenvalue < 1.0))
    throw ConfigError(source, 0, p + ".min_relative_eigenvalue", "a share in [0, 1)",
                      std::to_string(min_relative_eigenvalue));
  if (!(std::isfinite(min_eigenvalue) && min_eigenvalue >= 0.0))
    throw ConfigError(source, 0, p + ".min_eigenvalue", "a finite eigenvalue threshold >= 0",
                      std::to_string(min_eigenvalue));
  if (!(std::isfinite(rotation_length_scale_m) && rotation_length_scale_m > 0.0))
    throw ConfigError(source, 0, p + ".rotation_length_scale_m", "a finite length > 0 m",
                      std::to_string(rotation_length_scale_m));
}

DegeneracyReport analyzeDegeneracy(const Matrix6d& information, const DegeneracyConfig& config) {
  const double l = config.rotation_length_scale_m;
  Vector6d s;
  s << 1.0, 1.0, 1.0, 1.0 / l, 1.0 / l, 1.0 / l;
  const Matrix6d Hs = s.asDiagonal() * (0.5 * (information + information.transpose())) * s.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(Hs);
  DegeneracyReport rep;
  rep.eigenvalues = es.eigenvalues();
  const double trace_tt = Hs.topLeftCorner<3, 3>().trace();
  rep.relative_eigenvalues = trace_tt > 0.0 ? Vector6d(rep.eigenvalues / trace_tt) : Vector6d::Zero();
  const Matrix6d U = es.eigenvectors();  // orthonormal, in the scaled tangent y = S^-1 dx
  Matrix6d P_y = Matrix6d::Zero();
  for (int i = 0; i < 6; ++i) {
    rep.degenerate[std::size_t(i)] = rep.eigenvalues[i] < config.min_eigenvalue ||
                                     rep.relative_eigenvalues[i] < config.min_relative_eigenvalue;
    if (rep.degenerate[std::size_t(i)]) {
      ++rep.num_degenerate;
    } else {
      P_y += U.col(i) * U.col(i).transpose();
    }
    rep.eigenvectors.col(i) = (s.asDiagonal() * U.col(i)).normalized();
  }
  // dx = S y: P_x = S P_y S^-1.
  rep.projection = s.asDiagonal() * P_y * s.cwiseInverse().asDiagonal();
  return rep;
}

Eigen::Matrix<double, 6, Eigen::Dynamic> DegeneracyReport::degenerateDirections() const {
  Eigen::Matrix<double, 6, Eigen::Dynamic> D(6, num_degenerate);
  int c = 0;
  for (int i = 0; i < 6; ++i)
    if (degenerate[std::size_t(i)]) D.col(c++) = eigenvectors.col(i);
  return D;
}

double DegeneracyReport::degenerateFraction(const Vector6d& d) const {
  const double n = d.norm();
  if (!(n > 0.0)) return 0.0;
  // (I - P) d is the degenerate component of d (P is an oblique projection when l != 1).
  return ((Matrix6d::Identity() - projection) * (d / n)).norm();
}

double DegeneracyReport::conditionNumber() const {
  if (!(eigenvalues[0] > 0.0)) return std::numeric_limits<double>::infinity();
  return eigenvalues[5] / eigenvalues[0];
}

void PoseInformation::addJacobian(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 6>>& J) {
  H_.noalias() += J.transpose() * J;
  rows_ += std::size_t(J.rows());
}

void PoseInformation::addPlanePoint(const Eigen::Vector3d& n_w, const Eigen::Matrix3d& R_w_b,
                                    const Eigen::Vector3d& p_b, double weight) {
  Eigen::Matrix<double, 1, 6> J;
  J.leftCols<3>() = n_w.transpose();
  J.rightCols<3>() = -n_w.transpose() * R_w_b * so3::hat<double>(p_b);
  H_.noalias() += weight * J.transpose() * J;
  ++rows_;
}

bool PoseInformation::addFactor(const Factor& f, const double* const* parameters, int block) {
  if (block < 0 || block >= f.numBlocks() || f.tangentDim(block) != 6) return false;
  const int m = f.residualDim();
  Eigen::VectorXd r(m);
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(std::size_t(f.numBlocks()));
  std::vector<double*> jac(std::size_t(f.numBlocks()), nullptr);
  J[std::size_t(block)].resize(m, 6);
  jac[std::size_t(block)] = J[std::size_t(block)].data();
  if (!f.evaluateWhitened(parameters, r.data(), jac.data())) return false;
  const Eigen::Matrix<double, Eigen::Dynamic, 6> Jb = J[std::size_t(block)];
  addJacobian(Jb);
  return true;
}

std::size_t PoseInformation::addFactors(const std::vector<std::shared_ptr<Factor>>& factors, Key pose,
                                        const Values& values) {
  std::size_t added = 0;
  std::vector<const double*> params;
  for (const std::shared_ptr<Factor>& f : factors) {
    if (!f || !f->involves(pose)) continue;
    params.clear();
    int block = -1;
    for (int i = 0; i < f->numBlocks(); ++i) {
      params.push_back(values.data(f->key(i)));
      if (f->key(i) == pose) block = i;
    }
    if (addFactor(*f, params.data(), block)) ++added;
  }
  return added;
}

std::optional<Eigen::MatrixXd> marginalRowsW(const Matrix6d& H, const Eigen::Matrix3d& R_w_b,
                                             const std::array<bool, 6>& keep_w, double share) {
  return marginalRows(H, Eigen::Matrix3d::Identity(), R_w_b, keep_w, share);
}

double translationInformationShare(const Matrix6d& H, const Eigen::Vector3d& u_w) {
  const double n = u_w.norm();
  if (!u_w.allFinite() || !(n > 0.0)) throw std::invalid_argument("translationInformationShare: u must be finite and non-zero");
  const Eigen::Matrix3d Htt = 0.5 * (H.topLeftCorner<3, 3>() + H.topLeftCorner<3, 3>().transpose());
  const double trace = Htt.trace();
  if (!(trace > 0.0)) return 0.0;
  const Eigen::Vector3d u = u_w / n;
  return std::clamp(u.dot(Htt * u) / trace, 0.0, 1.0);
}

std::optional<Eigen::Matrix3d> horizontalTrackFrame(const Eigen::Vector3d& forward_w) {
  const Eigen::Vector3d horizontal_w(forward_w.x(), forward_w.y(), 0.0);
  if (!horizontal_w.allFinite() || !(horizontal_w.norm() > 1e-9)) return std::nullopt;
  const Eigen::Vector3d along_w = horizontal_w.normalized();
  Eigen::Matrix3d R_w_track;
  R_w_track << along_w, Eigen::Vector3d(-along_w.y(), along_w.x(), 0.0), Eigen::Vector3d::UnitZ();
  return R_w_track;
}

bool isCorridor(const Matrix6d& H, const Eigen::Vector3d& forward_w, double ratio) {
  const std::optional<Eigen::Matrix3d> R_w_track = horizontalTrackFrame(forward_w);
  if (!(ratio > 0.0) || !R_w_track) return false;
  return translationInformationShare(H, R_w_track->col(0)) < ratio * translationInformationShare(H, R_w_track->col(1));
}

std::optional<Eigen::MatrixXd> marginalRows(const Matrix6d& H, const Eigen::Matrix3d& R_w_a,
                                            const Eigen::Matrix3d& R_w_b, const std::array<bool, 6>& keep_a,
                                            double share) {
  if (!H.allFinite() || !R_w_a.allFinite() || !R_w_b.allFinite() || !(share > 0.0) || !std::isfinite(share))
    throw std::invalid_argument("marginalRows: H, R_w_a, R_w_b and share must be finite, share > 0");
  if (!(R_w_a.transpose() * R_w_a).isApprox(Eigen::Matrix3d::Identity(), 1e-9))
    throw std::invalid_argument("marginalRows: R_w_a must be orthonormal");
  // x_a = A x with A = diag(R_w_a^T, R_w_b) (orthonormal, so H_a = A^-T H A^-1 = A H A^T). Kept
  // coordinates x_k = S x, marginalised ones x_m = M x (S, M: those rows of A).
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  A.topLeftCorner<3, 3>() = R_w_a.transpose();
  A.bottomRightCorner<3, 3>() = R_w_b;
  const int nk = static_cast<int>(std::count(keep_a.begin(), keep_a.end(), true));
  if (nk == 0 || nk == 6) throw std::invalid_argument("marginalRows: keep 1 to 5 of the 6 coordinates");
  Eigen::MatrixXd S(nk, 6), M(6 - nk, 6);
  for (int i = 0, ik = 0, im = 0; i < 6; ++i) {
    if (keep_a[std::size_t(i)]) S.row(ik++) = A.row(i);
    else M.row(im++) = A.row(i);
  }
  const Eigen::MatrixXd Hkk = S * H * S.transpose(), Hkm = S * H * M.transpose(), Hmm = M * H * M.transpose();
  // Eigenvalues below this share of the largest of H count as none (rounding of sums of ~10^3 rows).
  const double tiny = 1e-12 * std::max(H.cwiseAbs().maxCoeff(), std::numeric_limits<double>::min());
  // Marginal over x_m: the information about x_k whatever x_m (Schur complement, with the
  // pseudo-inverse of Hmm: coordinates H says nothing about drop out).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> em(Hmm);
  Eigen::MatrixXd Hmm_pinv = Eigen::MatrixXd::Zero(Hmm.rows(), Hmm.cols());
  for (Eigen::Index i = 0; i < Hmm.rows(); ++i)
    if (em.eigenvalues()(i) > tiny)
      Hmm_pinv += em.eigenvectors().col(i) * em.eigenvectors().col(i).transpose() / em.eigenvalues()(i);
  const Eigen::MatrixXd Mk = share * (Hkk - Hkm * Hmm_pinv * Hkm.transpose());
  // r = D^1/2 U^T x_k over the eigen-directions of Mk that hold information.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ek(0.5 * (Mk + Mk.transpose()));
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i = 0; i < ek.eigenvalues().size(); ++i)
    if (ek.eigenvalues()(i) > share * tiny) rows.push_back(i);
  if (rows.empty()) return std::nullopt;
  Eigen::MatrixXd J(static_cast<Eigen::Index>(rows.size()), 6);
  for (std::size_t r = 0; r < rows.size(); ++r)
    J.row(static_cast<Eigen::Index>(r)) =
        std::sqrt(ek.eigenvalues()(rows[r])) * ek.eigenvectors().col(rows[r]).transpose() * S;
  return J;
}

}  // namespace raillomer::lidar
