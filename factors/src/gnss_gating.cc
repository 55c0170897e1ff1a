#include "raillomer/factors/gnss_gating.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace raillomer::factors {
namespace {

// Regularized lower incomplete gamma P(a, x), a > 0, x >= 0.
double lowerRegularizedGamma(double a, double x) {
  if (x <= 0.0) return 0.0;
  const double eps = std::numeric_limits<double>::epsilon();
  const int max_terms = 1000;  // both expansions converge in < 100 terms for a <= 50
  const double log_prefix = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1.0) {
    // Series: P = x^a e^-x / Gamma(a+1) * sum_n x^n / ((a+1)...(a+n)).
    double term = 1.0 / a;
    double sum = term;
    for (int n = 1; n < max_terms; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * eps) break;
    }
    return sum * std::exp(log_prefix);
  }
  // Continued fraction for Q = 1 - P (modified Lentz):
  // Q = x^a e^-x / Gamma(a) * 1/(x+1-a- 1(1-a)/(x+3-a- 2(2-a)/(x+5-a- ...))).
  const double tiny = 1e-300;
  double b = x + 1.0 - a;
  double c = 1.0 / tiny;
  double d = 1.0 / b;
  double h = d;
  for (int n = 1; n < max_terms; ++n) {
    const double an = -n * (n - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < eps) break;
  }
  return 1.0 - std::exp(log_prefix) * h;
}

Eigen::Matrix3d checkedSpd(const Eigen::Matrix3d& S, const char* what, Eigen::LLT<Eigen::Matrix3d>* llt) {
  const Eigen::Matrix3d Ssym = 0.5 * (S + S.transpose());
  llt->compute(Ssym);
  if (!S.allFinite() || llt->info() != Eigen::Success || (S - S.transpose()).norm() > 1e-9 * S.norm()) {
    std::ostringstream os;
    os << "gnss gating: " << what << " is not symmetric positive definite:\n" << S;
    throw std::invalid_argument(os.str());
  }
  return Ssym;
}

}  // namespace

double chiSquareCdf(double x, int dof) {
  if (dof < 1) {
    std::ostringstream os;
    os << "chi-square: " << dof << " degrees of freedom; expected at least 1";
    throw std::invalid_argument(os.str());
  }
  if (!(x > 0.0)) return 0.0;
  if (std::isinf(x)) return 1.0;
  return lowerRegularizedGamma(0.5 * dof, 0.5 * x);
}

double chiSquareQuantile(double probability, int dof) {
  if (!(probability > 0.0 && probability < 1.0)) {
    std::ostringstream os;
    os << "chi-square quantile: probability " << probability << " is outside (0, 1)";
    throw std::invalid_argument(os.str());
  }
  chiSquareCdf(1.0, dof);  // validates dof
  // Bracket [lo, hi] with cdf(lo) < p <= cdf(hi), then bisect: the CDF is increasing, so
  // bisection converges unconditionally; 200 halvings reach the spacing of doubles.
  double lo = 0.0;
  double hi = static_cast<double>(dof) + 1.0;
  while (chiSquareCdf(hi, dof) < probability) {
    lo = hi;
    hi *= 2.0;
  }
  for (int i = 0; i < 200 && hi - lo > 4.0 * std::numeric_limits<double>::epsilon() * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (chiSquareCdf(mid, dof) < probability) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

double mahalanobisSquared(const Eigen::Vector3d& r, const Eigen::Matrix3d& S) {
  Eigen::LLT<Eigen::Matrix3d> llt;
  checkedSpd(S, "innovation covariance", &llt);
  return r.dot(llt.solve(r));
}

GnssChiSquareGate::GnssChiSquareGate(double probability, int dof)
    : probability_(probability), threshold_(chiSquareQuantile(probability, dof)) {}

bool GnssChiSquareGate::accept(const Eigen::Vector3d& innovation, const Eigen::Matrix3d& S, double* d2) const {
  const double m = mahalanobisSquared(innovation, S);
  if (d2) *d2 = m;
  return m <= threshold_;
}

Eigen::Vector3d generalizedCovarianceRatios(const Eigen::Matrix3d& cov_est, const Eigen::Matrix3d& cov_fix) {
  Eigen::LLT<Eigen::Matrix3d> llt_est;
  Eigen::LLT<Eigen::Matrix3d> llt_fix;
  const Eigen::Matrix3d E = checkedSpd(cov_est, "estimated position covariance", &llt_est);
  checkedSpd(cov_fix, "reported fix covariance", &llt_fix);
  // With Sigma_fix = L L^T: Sigma_est u = lambda L L^T u  <=>  (L^-1 Sigma_est L^-T) w = lambda w.
  const Eigen::Matrix3d L = llt_fix.matrixL();
  const Eigen::Matrix3d Linv = L.triangularView<Eigen::Lower>().solve(Eigen::Matrix3d::Identity());
  const Eigen::Matrix3d M = Linv * E * Linv.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
  return es.eigenvalues();
}

bool estimateCovarianceExceedsFix(const Eigen::Matrix3d& cov_est, const Eigen::Matrix3d& cov_fix,
                                  CovarianceComparison how) {
  switch (how) {
    case CovarianceComparison::Trace: {
      Eigen::LLT<Eigen::Matrix3d> llt;
      checkedSpd(cov_est, "estimated position covariance", &llt);
      checkedSpd(cov_fix, "reported fix covariance", &llt);
      return cov_est.trace() > cov_fix.trace();
    }
    case CovarianceComparison::AnyDirection:
      return generalizedCovarianceRatios(cov_est, cov_fix).maxCoeff() > 1.0;
    case CovarianceComparison::AllDirections:
      return generalizedCovarianceRatios(cov_est, cov_fix).minCoeff() > 1.0;
  }
  return false;
}

}  // namespace raillomer::factors
