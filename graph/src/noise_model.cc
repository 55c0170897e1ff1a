#include "raillomer/graph/noise_model.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace raillomer {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

NoiseModel::NoiseModel(Kind kind, Eigen::MatrixXd R) : kind_(kind), dim_(static_cast<int>(R.rows())), R_(std::move(R)) {
  if (kind_ != Kind::SqrtInformation) inv_sigmas_ = R_.diagonal();
  lower_triangular_ = kind_ == Kind::SqrtInformation && R_.isLowerTriangular(0.0);
}

namespace {
// Whitening must not allocate (it runs inside every factor evaluation): products go through a
// per-thread scratch that grows once. A lower-triangular R (from covariance()) uses the
// triangular product; a residual with such an R is whitened in place from the last row up
// (row i needs entries k <= i, not yet overwritten).
thread_local std::vector<double> t_whiten_scratch;  // grows to the largest product, never shrinks
double* scratch(size_t n) {
  if (t_whiten_scratch.size() < n) t_whiten_scratch.resize(n);
  return t_whiten_scratch.data();
}
}  // namespace

std::shared_ptr<const NoiseModel> NoiseModel::isotropic(int dim, double sigma) {
  if (dim <= 0) throw std::invalid_argument("isotropic noise: dimension must be positive");
  if (!(sigma > 0.0) || !std::isfinite(sigma))
    throw std::invalid_argument("isotropic noise: sigma must be positive and finite, got " + std::to_string(sigma));
  Eigen::MatrixXd R = Eigen::MatrixXd::Identity(dim, dim) / sigma;
  return std::shared_ptr<const NoiseModel>(new NoiseModel(Kind::Isotropic, std::move(R)));
}

std::shared_ptr<const NoiseModel> NoiseModel::diagonal(const Eigen::VectorXd& sigmas) {
  if (sigmas.size() == 0) throw std::invalid_argument("diagonal noise: no sigmas");
  for (int i = 0; i < sigmas.size(); ++i) {
    if (!(sigmas[i] > 0.0) || !std::isfinite(sigmas[i]))
      throw std::invalid_argument("diagonal noise: sigma " + std::to_string(i) +
                                  " must be positive and finite, got " + std::to_string(sigmas[i]));
  }
  Eigen::MatrixXd R = sigmas.cwiseInverse().asDiagonal();
  return std::shared_ptr<const NoiseModel>(new NoiseModel(Kind::Diagonal, std::move(R)));
}

std::shared_ptr<const NoiseModel> NoiseModel::sqrtInformation(const Eigen::MatrixXd& R) {
  if (R.rows() == 0 || R.rows() != R.cols())
    throw std::invalid_argument("sqrt-information noise: matrix must be square and non-empty");
  if (!R.allFinite()) throw std::invalid_argument("sqrt-information noise: matrix has NaN/Inf");
  return std::shared_ptr<const NoiseModel>(new NoiseModel(Kind::SqrtInformation, R));
}

std::shared_ptr<const NoiseModel> NoiseModel::covariance(const Eigen::MatrixXd& Sigma) {
  if (Sigma.rows() == 0 || Sigma.rows() != Sigma.cols())
    throw std::invalid_argument("covariance noise: matrix must be square and non-empty");
  // LLT reads only the lower triangle, so an asymmetric matrix would be silently taken as its
  // lower half mirrored. Covariances computed in floating point (A A^T, inverses) are symmetric
  // to ~1e-15 relative; 1e-9 of the largest entry accepts those and rejects typing mistakes.
  constexpr double kSymmetryRelTol = 1e-9;
  if ((Sigma - Sigma.transpose()).cwiseAbs().maxCoeff() > kSymmetryRelTol * Sigma.cwiseAbs().maxCoeff())
    throw std::invalid_argument("covariance noise: matrix is not symmetric");
  Eigen::LLT<Eigen::MatrixXd> llt(Sigma);
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument("covariance noise: matrix is not symmetric positive definite");
  const Eigen::MatrixXd L = llt.matrixL();
  const Eigen::MatrixXd R = L.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(Sigma.rows(), Sigma.cols()));
  return sqrtInformation(R);
}

Eigen::MatrixXd NoiseModel::covarianceMatrix() const {
  const Eigen::MatrixXd info = R_.transpose() * R_;
  return info.inverse();
}

void NoiseModel::whitenResidual(double* r) const {
  Eigen::Map<Eigen::VectorXd> v(r, dim_);
  if (lower_triangular_) {
    for (int i = dim_ - 1; i >= 0; --i) v[i] = R_.row(i).head(i + 1).dot(v.head(i + 1));
  } else if (kind_ == Kind::SqrtInformation) {
    Eigen::Map<Eigen::VectorXd> tmp(scratch(dim_), dim_);
    tmp.noalias() = R_ * v;
    v = tmp;
  } else {
    v.array() *= inv_sigmas_.array();
  }
}

void NoiseModel::whitenJacobian(double* J, int cols) const {
  Eigen::Map<RowMat> M(J, dim_, cols);
  if (lower_triangular_) {
    Eigen::Map<RowMat> tmp(scratch(static_cast<size_t>(dim_) * cols), dim_, cols);
    tmp.noalias() = R_.triangularView<Eigen::Lower>() * M;
    M = tmp;
  } else if (kind_ == Kind::SqrtInformation) {
    Eigen::Map<RowMat> tmp(scratch(static_cast<size_t>(dim_) * cols), dim_, cols);
    tmp.noalias() = R_ * M;
    M = tmp;
  } else {
    M.array().colwise() *= inv_sigmas_.array();
  }
}

std::string NoiseModel::describe() const {
  std::ostringstream os;
  switch (kind_) {
    case Kind::Isotropic: os << "isotropic(dim " << dim_ << ", sigma " << 1.0 / inv_sigmas_[0] << ")"; break;
    case Kind::Diagonal: {
      os << "diagonal(sigmas";
      for (int i = 0; i < dim_; ++i) os << " " << 1.0 / inv_sigmas_[i];
      os << ")";
      break;
    }
    case Kind::SqrtInformation: os << "sqrt_information(dim " << dim_ << ")"; break;
  }
  return os.str();
}

}  // namespace raillomer
