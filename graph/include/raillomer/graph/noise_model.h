#pragma once
// Gaussian noise models: a square-root information matrix R (R^T R = Sigma^-1) that whitens a
// factor's residual and Jacobians (r_w = R r, J_w = R J). Factors return unwhitened residuals;
// the adapter and the marginalizer whiten. Isotropic and diagonal models skip the dense product.
#include <memory>
#include <string>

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

  void whitenResidual(double* r) const;
  // J is row-major dim() x cols.
  void whitenJacobian(double* J, int cols) const;
  std::string describe() const;

 private:
  NoiseModel(Kind kind, Eigen::MatrixXd R);
  Kind kind_;
  int dim_;
  Eigen::MatrixXd R_;
  Eigen::VectorXd inv_sigmas_;  // isotropic / diagonal
  bool lower_triangular_ = false;  // R lower triangular (covariance()): whitened in place
};

using NoiseModelPtr = std::shared_ptr<const NoiseModel>;

}  // namespace raillomer
