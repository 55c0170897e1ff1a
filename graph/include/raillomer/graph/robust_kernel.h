#pragma once
// Robust kernels, applied outside the factors (by the Ceres adapter as a ceres::LossFunction,
// by the marginalizer through the same correction Ceres applies). Convention as in Ceres: for
// s = |r_w|^2 the cost is 1/2 rho(s), rho(s) ~ s near zero; evaluate() returns
// [rho(s), rho'(s), rho''(s)].
//   Huber(d):  rho = s for s <= d^2, 2 d sqrt(s) - d^2 beyond
//   Cauchy(c): rho = c^2 log(1 + s / c^2)
//   Tukey(c):  rho = c^2/3 (1 - (1 - s/c^2)^3) for s <= c^2, c^2/3 beyond
#include <memory>
#include <string>

namespace raillomer {

class RobustKernel {
 public:
  enum class Kind { Huber, Cauchy, Tukey };
  static std::shared_ptr<const RobustKernel> huber(double scale);
  static std::shared_ptr<const RobustKernel> cauchy(double scale);
  static std::shared_ptr<const RobustKernel> tukey(double scale);

  Kind kind() const { return kind_; }
  double scale() const { return scale_; }
  void evaluate(double s, double rho[3]) const;
  std::string describe() const;

  // Triggs' correction (the one Ceres applies): rescaled residual r' and Jacobians J' whose
  // Gauss-Newton model 1/2 |r' + J' dx|^2 matches the second-order model of 1/2 rho(|r + J dx|^2).
  struct Correction {
    double rho = 0.0;             // rho(s)
    double sqrt_rho1 = 1.0;       // sqrt(rho'(s))
    double residual_scale = 1.0;  // r' = residual_scale * r
    double alpha_sq_norm = 0.0;   // J' = sqrt_rho1 (J - alpha_sq_norm r r^T J)
    // Call for every Jacobian block BEFORE applyResidual; r is the uncorrected residual.
    void applyJacobian(const double* r, int dim, double* J, int cols) const;
    void applyResidual(double* r, int dim) const;
  };
  Correction correction(const double* r, int dim) const;

 private:
  RobustKernel(Kind kind, double scale) : kind_(kind), scale_(scale) {}
  Kind kind_;
  double scale_;
};

using RobustKernelPtr = std::shared_ptr<const RobustKernel>;

}  // namespace raillomer
