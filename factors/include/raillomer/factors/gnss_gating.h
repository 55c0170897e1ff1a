#pragma once
// Gating of GNSS fixes before they become factors (paper Sec. IV-D).
//
// 1. Chi-square outlier test. The innovation r = predicted antenna position - fix (the
//    GnssPositionFactor / GnssPreintegratedFactor residual at the current estimate) with its
//    combined covariance S (fix covariance + propagated estimate covariance) gives the squared
//    Mahalanobis distance d^2 = r^T S^-1 r, chi-square distributed with 3 DoF for a consistent
//    fix. The fix is accepted when d^2 <= chi2_quantile(probability, dof). The quantile is
//    computed (no table): the regularized lower incomplete gamma P(k/2, x/2) (series below
//    a+1, continued fraction above), inverted by bisection to double precision.
//
// 2. The paper's usage rule: "the GNSS factor is added when the estimated position covariance
//    is larger than the reported GNSS covariance". "Larger" between two covariance matrices is
//    made precise by CovarianceComparison, chosen in the config:
//      Trace          trace(Sigma_est) > trace(Sigma_fix)   (total variance, metres^2)
//      AnyDirection   some direction u has u^T Sigma_est u > u^T Sigma_fix u, i.e. the largest
//                     generalized eigenvalue of (Sigma_est, Sigma_fix) exceeds 1: the fix is
//                     more certain than the estimate along at least one axis (Sigma_est is not
//                     <= Sigma_fix in the Loewner order)
//      AllDirections  every direction: the smallest generalized eigenvalue exceeds 1
//                     (Sigma_est - Sigma_fix positive definite: the fix is better on every axis)
//    Sigma_fix must be symmetric positive definite (std::invalid_argument otherwise).
#include <Eigen/Core>

namespace raillomer::factors {

// Chi-square CDF P(X <= x) for `dof` degrees of freedom (x >= 0, dof >= 1).
double chiSquareCdf(double x, int dof);

// The x with chiSquareCdf(x, dof) = probability, 0 < probability < 1. Throws
// std::invalid_argument naming the bad value otherwise.
double chiSquareQuantile(double probability, int dof);

// r^T S^-1 r; throws std::invalid_argument if S is not symmetric positive definite.
double mahalanobisSquared(const Eigen::Vector3d& r, const Eigen::Matrix3d& S);

class GnssChiSquareGate {
 public:
  // probability: the gate's acceptance probability for consistent fixes (config key, e.g.
  // gnss.gate_probability = 0.99). Throws std::invalid_argument outside (0, 1).
  explicit GnssChiSquareGate(double probability, int dof = 3);
  double threshold() const { return threshold_; }  // chi-square quantile, dimensionless
  double probability() const { return probability_; }
  // True when the fix passes; *d2 (optional) receives r^T S^-1 r.
  bool accept(const Eigen::Vector3d& innovation, const Eigen::Matrix3d& S, double* d2 = nullptr) const;

 private:
  double probability_;
  double threshold_;
};

enum class CovarianceComparison { Trace, AnyDirection, AllDirections };

// Generalized eigenvalues lambda of Sigma_est u = lambda Sigma_fix u, ascending.
Eigen::Vector3d generalizedCovarianceRatios(const Eigen::Matrix3d& cov_est, const Eigen::Matrix3d& cov_fix);

// The paper's rule: use the fix only when the estimate's position covariance exceeds the
// fix's covariance in the sense `how` (see the header comment).
bool estimateCovarianceExceedsFix(const Eigen::Matrix3d& cov_est, const Eigen::Matrix3d& cov_fix,
                                  CovarianceComparison how);

}  // namespace raillomer::factors
