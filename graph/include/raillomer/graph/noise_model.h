#pragma once
// Gaussian noise models: a square-root information matrix R (R^T R = Sigma^-1) that whitens a
// factor's residual and Jacobians (r_w = R r, J_w = R J). Factors return unwhitened residuals;
// the adapter and the marginalizer whiten. Isotropic and diagonal models skip the dense product;
// a triangular R (lower from covariance(), or any R that happens to be triangular) is applied in
// place, reading only its triangle. Whitening never allocates except once per thread for a
// general (non-triangular) R, whose scratch grows to the largest product.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace raillomer {

class NoiseModel {
 public:
  enum class Kind { Isotropic, Diagonal, SqrtInformation };

  static std::shared_ptr<const NoiseModel> isotropic(int dim, double sigma);
  static std::shared_ptr<const NoiseModel> diagonal(const Eigen::VectorXd& sigmas);
  // R is square with R^T R = Sigma^-1 (any such factor; need not be triangular).
  static std::shared_ptr<const NoiseModel> sqrtInformation(const Eigen::MatrixXd& R);
  // From a covariance Sigma = L L^T: R = L^-1. Throws std::invalid_argument if not SPD.
  static std::shared_ptr<const NoiseModel> covariance(const Eigen::MatrixXd& Sigma);

  int dim() const { return dim_; }
  Kind kind() const { return kind_; }
  const Eigen::MatrixXd& sqrtInformationMatrix() const { return R_; }
  Eigen::MatrixXd covarianceMatrix() const;

  // The dim() diagonal entries 1/sigma_i of R for isotropic and diagonal models (row i of a
  // residual or Jacobian is whitened by multiplying it by entry i), nullptr for a general R.
  // Lets a caller (the Ceres adapter) whiten inline without a call per block.
  const double* diagonalSqrtInformation() const {
    return kind_ == Kind::SqrtInformation ? nullptr : inv_sigmas_.data();
  }

  void whitenResidual(double* r) const;
  // J is row-major dim() x cols. Several Jacobian blocks placed side by side in one row-major
  // dim() x (sum of their columns) matrix are whitened in one call (what the adapter does).
  void whitenJacobian(double* J, int cols) const;
  std::string describe() const;

 private:
  NoiseModel(Kind kind, Eigen::MatrixXd R);
  Kind kind_;
  int dim_;
  Eigen::MatrixXd R_;
  Eigen::VectorXd inv_sigmas_;  // isotropic / diagonal
  // General R: a row-major copy for the blocked product, and its triangular structure (a
  // triangular R is applied in place).
  enum class Structure { Lower, Upper, Dense };
  Structure structure_ = Structure::Dense;
  std::vector<double> R_row_major_;
};

using NoiseModelPtr = std::shared_ptr<const NoiseModel>;

}  // namespace raillomer
