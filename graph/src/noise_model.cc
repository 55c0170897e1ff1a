#include "raillomer/graph/noise_model.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace raillomer {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

NoiseModel::NoiseModel(Kind kind, Eigen::MatrixXd R) : kind_(kind), dim_(static_cast<int>(R.rows())), R_(std::move(R)) {
  if (kind_ != Kind::SqrtInformation) inv_sigmas_ = R_.diagonal();
}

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
  if (kind_ == Kind::SqrtInformation) {
    v = (R_ * v).eval();
  } else {
    v.array() *= inv_sigmas_.array();
  }
}

void NoiseModel::whitenJacobian(double* J, int cols) const {
  Eigen::Map<RowMat> M(J, dim_, cols);
  if (kind_ == Kind::SqrtInformation) {
    M = (R_ * M).eval();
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
