#include "raillomer/lidar/degeneracy.h"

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

std::optional<Eigen::Matrix<double, 4, 6>> translationYawRows(const Matrix6d& H, const Eigen::Matrix3d& R_w_b,
                                                              double share) {
  if (!H.allFinite() || !R_w_b.allFinite() || !(share > 0.0) || !std::isfinite(share))
    throw std::invalid_argument("translationYawRows: H, R_w_b and share must be finite, share > 0");
  // x_w = A x with A = diag(I, R_w_b) (orthonormal, so H_w = A^-T H A^-1 = A H A^T). Kept
  // coordinates x_k = x_w[0, 1, 2, 5] = S x, tilt x_t = x_w[3, 4] = T x (S, T: those rows of A).
  Eigen::Matrix<double, 4, 6> S = Eigen::Matrix<double, 4, 6>::Zero();
  S.topLeftCorner<3, 3>().setIdentity();
  S.row(3).tail<3>() = R_w_b.row(2);  // the z component of R_w_b dtheta
  Eigen::Matrix<double, 2, 6> T = Eigen::Matrix<double, 2, 6>::Zero();
  T.row(0).tail<3>() = R_w_b.row(0);
  T.row(1).tail<3>() = R_w_b.row(1);
  const Eigen::Matrix4d Hkk = S * H * S.transpose();
  const Eigen::Matrix<double, 4, 2> Hkt = S * H * T.transpose();
  const Eigen::Matrix2d Htt = T * H * T.transpose();
  const Eigen::LDLT<Eigen::Matrix2d> ldlt(Htt);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0.0).all()) return std::nullopt;
  // Marginal over the tilt: the information about x_k whatever the tilt (Schur complement).
  const Eigen::Matrix4d M = share * (Hkk - Hkt * ldlt.solve(Hkt.transpose()));
  const Eigen::LLT<Eigen::Matrix4d> llt(0.5 * (M + M.transpose()));
  if (llt.info() != Eigen::Success) return std::nullopt;
  // r = U x_k with U^T U = M.
  return Eigen::Matrix<double, 4, 6>(Eigen::Matrix4d(llt.matrixU()) * S);
}

}  // namespace raillomer::lidar
