// Noise models (whitening r_w = R r, J_w = R J with R^T R = Sigma^-1) and robust kernels
// (rho and its derivatives, Triggs' correction as Ceres applies it).
#include <cmath>
#include <limits>
#include <random>
#include <vector>


#include "raillomer/graph/noise_model.h"
#include "raillomer/graph/robust_kernel.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using namespace raillomer;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Whitening is one matrix product of order-one entries: round-off only, ~1e-15 relative.
constexpr double kProductTol = 1e-12;

Eigen::MatrixXd randomMatrix(std::mt19937_64& rng, int rows, int cols) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd M(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) M(i, j) = n(rng);
  return M;
}

// Random SPD covariance with condition number around 1e2 (A A^T + I/10).
Eigen::MatrixXd randomCovariance(std::mt19937_64& rng, int dim) {
  const Eigen::MatrixXd A = randomMatrix(rng, dim, dim);
  return A * A.transpose() + 0.1 * Eigen::MatrixXd::Identity(dim, dim);
}

// Checks that the model whitens residual and a row-major Jacobian exactly as R r and R J.
void checkWhitening(const NoiseModel& model, std::mt19937_64& rng) {
  const int dim = model.dim();
  const int cols = 5;
  const Eigen::MatrixXd& R = model.sqrtInformationMatrix();
  REQUIRE(R.rows() == dim);
  REQUIRE(R.cols() == dim);
  const Eigen::VectorXd r = randomMatrix(rng, dim, 1);
  Eigen::VectorXd rw = r;
  model.whitenResidual(rw.data());
  const Eigen::VectorXd expected_r = R * r;
  REQUIRE((rw - expected_r).cwiseAbs().maxCoeff() < kProductTol * (1.0 + expected_r.cwiseAbs().maxCoeff()));

  const RowMat J = randomMatrix(rng, dim, cols);
  RowMat Jw = J;
  model.whitenJacobian(Jw.data(), cols);
  const RowMat expected_J = R * J;
  REQUIRE((Jw - expected_J).cwiseAbs().maxCoeff() < kProductTol * (1.0 + expected_J.cwiseAbs().maxCoeff()));
}

std::vector<RobustKernelPtr> allKernels(double scale) {
  return {RobustKernel::huber(scale), RobustKernel::cauchy(scale), RobustKernel::tukey(scale)};
}

constexpr double kKernelScale = 1.3;
// s on both sides of the threshold c^2 (Huber and Tukey switch there), never closer to it than
// 5%, so a central difference with relative step 1e-6 never straddles the switch.
const std::vector<double> kSFactors{1e-3, 0.1, 0.5, 0.95, 1.05, 2.0, 10.0, 100.0};

}  // namespace

TEST_CASE("Isotropic and diagonal noise whiten as R r and R J", "[graph][noise]") {
  std::mt19937_64 rng(201);
  const auto iso = NoiseModel::isotropic(4, 0.25);
  REQUIRE(iso->kind() == NoiseModel::Kind::Isotropic);
  REQUIRE((iso->sqrtInformationMatrix() - 4.0 * Eigen::MatrixXd::Identity(4, 4)).cwiseAbs().maxCoeff() == 0.0);
  checkWhitening(*iso, rng);

  Eigen::VectorXd sigmas(3);
  sigmas << 0.1, 2.0, 0.03;
  const auto diag = NoiseModel::diagonal(sigmas);
  REQUIRE(diag->kind() == NoiseModel::Kind::Diagonal);
  const Eigen::MatrixXd expected = sigmas.cwiseInverse().asDiagonal();
  REQUIRE((diag->sqrtInformationMatrix() - expected).cwiseAbs().maxCoeff() < 1e-12);
  checkWhitening(*diag, rng);
  // Sigma = diag(sigma^2).
  const Eigen::MatrixXd cov = sigmas.cwiseAbs2().asDiagonal();
  REQUIRE((diag->covarianceMatrix() - cov).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("Square-root information noise whitens with the full matrix", "[graph][noise]") {
  std::mt19937_64 rng(202);
  for (int trial = 0; trial < 20; ++trial) {
    // A full (not triangular) R, as allowed by the header.
    const Eigen::MatrixXd R = randomMatrix(rng, 6, 6) + 3.0 * Eigen::MatrixXd::Identity(6, 6);
    const auto model = NoiseModel::sqrtInformation(R);
    REQUIRE(model->kind() == NoiseModel::Kind::SqrtInformation);
    REQUIRE((model->sqrtInformationMatrix() - R).cwiseAbs().maxCoeff() == 0.0);
    checkWhitening(*model, rng);
    // covarianceMatrix() = (R^T R)^-1; checked through its product with the information.
    const Eigen::MatrixXd should_be_identity = model->covarianceMatrix() * (R.transpose() * R);
    REQUIRE((should_be_identity - Eigen::MatrixXd::Identity(6, 6)).cwiseAbs().maxCoeff() < 1e-9);
  }
}

TEST_CASE("Covariance noise gives R with R^T R = Sigma^-1", "[graph][noise]") {
  std::mt19937_64 rng(203);
  for (int trial = 0; trial < 20; ++trial) {
    const int dim = 1 + trial % 6;
    const Eigen::MatrixXd Sigma = randomCovariance(rng, dim);
    const auto model = NoiseModel::covariance(Sigma);
    REQUIRE(model->dim() == dim);
    const Eigen::MatrixXd& R = model->sqrtInformationMatrix();
    // R^T R Sigma = I; with cond(Sigma) <~ 1e3 round-off stays below ~1e-12, 1e-9 is generous.
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(dim, dim);
    REQUIRE((R.transpose() * R * Sigma - I).cwiseAbs().maxCoeff() < 1e-9);
    REQUIRE((model->covarianceMatrix() - Sigma).cwiseAbs().maxCoeff() < 1e-9 * Sigma.cwiseAbs().maxCoeff());
    checkWhitening(*model, rng);
    // Whitened residuals of samples r ~ N(0, Sigma) have unit covariance: E[R r r^T R^T] = R Sigma R^T = I.
    REQUIRE((R * Sigma * R.transpose() - I).cwiseAbs().maxCoeff() < 1e-9);
  }
}

TEST_CASE("Noise model constructors reject invalid input", "[graph][noise]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(NoiseModel::isotropic(0, 1.0), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::isotropic(-2, 1.0), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::isotropic(3, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::isotropic(3, -0.1), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::isotropic(3, nan), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::isotropic(3, inf), std::invalid_argument);

  CHECK_THROWS_AS(NoiseModel::diagonal(Eigen::VectorXd()), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::diagonal(Eigen::Vector3d(1.0, 0.0, 1.0)), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::diagonal(Eigen::Vector3d(1.0, -1.0, 1.0)), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::diagonal(Eigen::Vector3d(1.0, nan, 1.0)), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::diagonal(Eigen::Vector3d(inf, 1.0, 1.0)), std::invalid_argument);
  // The message names the offending entry.
  CHECK_THROWS_WITH(NoiseModel::diagonal(Eigen::Vector3d(1.0, 1.0, -3.0)), Catch::Contains("sigma 2"));

  CHECK_THROWS_AS(NoiseModel::sqrtInformation(Eigen::MatrixXd(0, 0)), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::sqrtInformation(Eigen::MatrixXd::Identity(3, 2)), std::invalid_argument);
  Eigen::MatrixXd R_nan = Eigen::MatrixXd::Identity(3, 3);
  R_nan(1, 2) = nan;
  CHECK_THROWS_AS(NoiseModel::sqrtInformation(R_nan), std::invalid_argument);

  CHECK_THROWS_AS(NoiseModel::covariance(Eigen::MatrixXd(0, 0)), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::covariance(Eigen::MatrixXd::Identity(2, 3)), std::invalid_argument);
  Eigen::Matrix2d indefinite;
  indefinite << 1.0, 2.0, 2.0, 1.0;  // eigenvalues 3 and -1
  CHECK_THROWS_AS(NoiseModel::covariance(indefinite), std::invalid_argument);
  CHECK_THROWS_AS(NoiseModel::covariance(Eigen::Matrix2d::Zero()), std::invalid_argument);
  // Not symmetric, hence not a covariance (a Cholesky that reads one triangle would accept it).
  Eigen::Matrix2d asymmetric;
  asymmetric << 1.0, 5.0, 0.0, 1.0;
  CHECK_THROWS_AS(NoiseModel::covariance(asymmetric), std::invalid_argument);
  Eigen::Matrix2d cov_nan = Eigen::Matrix2d::Identity();
  cov_nan(0, 0) = nan;
  CHECK_THROWS_AS(NoiseModel::covariance(cov_nan), std::invalid_argument);
}

TEST_CASE("Robust kernels: rho', rho'' equal central differences on both sides of the threshold", "[graph][robust]") {
  const double c2 = kKernelScale * kKernelScale;
  for (const auto& k : allKernels(kKernelScale)) {
    for (double f : kSFactors) {
      const double s = f * c2;
      const double h = 1e-6 * s;
      double rho[3], rp[3], rm[3];
      k->evaluate(s, rho);
      k->evaluate(s + h, rp);
      k->evaluate(s - h, rm);
      const double d1 = (rp[0] - rm[0]) / (2.0 * h);
      const double d2 = (rp[1] - rm[1]) / (2.0 * h);
      INFO(k->describe() << " s = " << s << " rho = [" << rho[0] << ", " << rho[1] << ", " << rho[2] << "] numeric ["
                         << d1 << ", " << d2 << "]");
      // Relative step 1e-6: truncation ~1e-12 relative, round-off ~eps / 1e-6 ~ 1e-10 relative
      // to rho / s; 1e-6 (scaled by the size of rho' and of rho'/s) leaves a wide margin.
      CHECK(d1 == Approx(rho[1]).margin(1e-6 * std::abs(rho[0] / s) + 1e-12).epsilon(1e-6));
      CHECK(d2 == Approx(rho[2]).margin(1e-6 * std::abs(rho[1] / s) + 1e-12).epsilon(1e-5));
      // Ceres convention: rho(s) ~ s near zero, rho' in [0, 1], rho never above s.
      CHECK(rho[1] >= 0.0);
      CHECK(rho[1] <= 1.0);
      CHECK(rho[0] <= s * (1.0 + 1e-15));
    }
    double rho0[3];
    k->evaluate(0.0, rho0);
    CHECK(rho0[0] == 0.0);
    CHECK(rho0[1] == 1.0);
  }
}

TEST_CASE("Robust kernels: closed forms at chosen points", "[graph][robust]") {
  // Hand-derived values for c = 2 (c^2 = 4), s = 9 (|r| = 3, beyond the threshold).
  double rho[3];
  RobustKernel::huber(2.0)->evaluate(9.0, rho);
  CHECK(rho[0] == Approx(2.0 * 2.0 * 3.0 - 4.0));  // 2 c |r| - c^2
  CHECK(rho[1] == Approx(2.0 / 3.0));             // c / |r|
  RobustKernel::cauchy(2.0)->evaluate(9.0, rho);
  CHECK(rho[0] == Approx(4.0 * std::log(1.0 + 9.0 / 4.0)));
  RobustKernel::tukey(2.0)->evaluate(9.0, rho);
  CHECK(rho[0] == Approx(4.0 / 3.0));  // constant c^2 / 3 beyond c
  CHECK(rho[1] == 0.0);
  RobustKernel::tukey(2.0)->evaluate(2.0, rho);  // inside: u = 1 - s/c^2 = 0.5
  CHECK(rho[0] == Approx(4.0 / 3.0 * (1.0 - 0.125)));
  CHECK(rho[1] == Approx(0.25));
  // Huber is C^1 at the threshold.
  double below[3], above[3];
  RobustKernel::huber(2.0)->evaluate(4.0 * (1.0 - 1e-12), below);
  RobustKernel::huber(2.0)->evaluate(4.0 * (1.0 + 1e-12), above);
  CHECK(below[0] == Approx(above[0]).epsilon(1e-9));
  CHECK(below[1] == Approx(above[1]).epsilon(1e-9));
  CHECK_THROWS_AS(RobustKernel::huber(0.0), std::invalid_argument);
  CHECK_THROWS_AS(RobustKernel::cauchy(-1.0), std::invalid_argument);
  CHECK_THROWS_AS(RobustKernel::tukey(std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
}

TEST_CASE("Triggs correction reproduces the local model of 1/2 rho(|r + J dx|^2)", "[graph][robust]") {
  // f(dx) = 1/2 rho(|r + J dx|^2). Exact derivatives at dx = 0:
  //   grad f = rho' J^T r,   Hess f = J^T (rho' I + 2 rho'' r r^T) J.
  // The corrected Gauss-Newton model 1/2 |r' + J' dx|^2 has gradient J'^T r' and Hessian J'^T J'.
  // Ceres (and so our correction) keeps the curvature term only when rho'' > 0; all three kernels
  // have rho'' <= 0 everywhere (checked below), where the model drops it: Hess = rho' J^T J,
  // which keeps the normal equations positive semi-definite.
  std::mt19937_64 rng(204);
  constexpr int kDim = 3, kCols = 4;
  const double c2 = kKernelScale * kKernelScale;
  for (const auto& k : allKernels(kKernelScale)) {
    for (double f : kSFactors) {
      const Eigen::VectorXd dir = randomMatrix(rng, kDim, 1).normalized();
      const Eigen::VectorXd r = std::sqrt(f * c2) * dir;
      const RowMat J = randomMatrix(rng, kDim, kCols);
      const double s = r.squaredNorm();
      double rho[3];
      k->evaluate(s, rho);
      INFO(k->describe() << " s = " << s << " rho'' = " << rho[2]);

      const RobustKernel::Correction corr = k->correction(r.data(), kDim);
      RowMat Jc = J;
      corr.applyJacobian(r.data(), kDim, Jc.data(), kCols);
      Eigen::VectorXd rc = r;
      corr.applyResidual(rc.data(), kDim);

      // Value: the correction carries rho(s) (the cost Ceres reports is 1/2 rho).
      CHECK(corr.rho == Approx(rho[0]).epsilon(1e-14));

      // Gradient: exact, against the analytic form and against central differences of f.
      const Eigen::VectorXd grad_model = Jc.transpose() * rc;
      const Eigen::VectorXd grad_exact = rho[1] * J.transpose() * r;
      auto fval = [&](const Eigen::VectorXd& dx) {
        double out[3];
        k->evaluate((r + J * dx).squaredNorm(), out);
        return 0.5 * out[0];
      };
      const double h = 1e-5;
      Eigen::VectorXd grad_num(kCols);
      RowMat hess_num(kCols, kCols);
      for (int a = 0; a < kCols; ++a) {
        Eigen::VectorXd ea = Eigen::VectorXd::Zero(kCols);
        ea[a] = h;
        grad_num[a] = (fval(ea) - fval(-ea)) / (2.0 * h);
        for (int b = 0; b < kCols; ++b) {
          Eigen::VectorXd eb = Eigen::VectorXd::Zero(kCols);
          eb[b] = h;
          hess_num(a, b) = (fval(ea + eb) - fval(ea - eb) - fval(-ea + eb) + fval(-ea - eb)) / (4.0 * h * h);
        }
      }
      const double gscale = 1.0 + grad_exact.cwiseAbs().maxCoeff();
      CHECK((grad_model - grad_exact).cwiseAbs().maxCoeff() < 1e-12 * gscale);
      // Central differences with h = 1e-5 on |f| <~ 1e2: error ~1e-9 (round-off) + 1e-10 (truncation).
      CHECK((grad_num - grad_exact).cwiseAbs().maxCoeff() < 1e-6 * gscale);

      // Hessian of f against its closed form (second differences: round-off ~eps |f| / h^2 ~ 1e-4
      // relative to order-one entries, hence the 1e-3 tolerance).
      const RowMat hess_exact =
          J.transpose() * (rho[1] * Eigen::MatrixXd::Identity(kDim, kDim) + 2.0 * rho[2] * r * r.transpose()) * J;
      const double hscale = 1.0 + hess_exact.cwiseAbs().maxCoeff();
      CHECK((hess_num - hess_exact).cwiseAbs().maxCoeff() < 1e-3 * hscale);

      const RowMat hess_model = Jc.transpose() * Jc;
      REQUIRE(rho[2] <= 0.0);  // the kernels we ship; the rho'' > 0 branch is unreachable with them
      CHECK((hess_model - rho[1] * J.transpose() * J).cwiseAbs().maxCoeff() < 1e-12 * hscale);
      CHECK(corr.alpha_sq_norm == 0.0);
    }
  }
}

TEST_CASE("Triggs correction zeroes a residual Tukey rejects and keeps small ones", "[graph][robust]") {
  const auto tukey = RobustKernel::tukey(1.0);
  Eigen::Vector3d r(2.0, 0.0, 0.0);  // |r| = 2 > c
  RowMat J = RowMat::Ones(3, 2);
  auto corr = tukey->correction(r.data(), 3);
  corr.applyJacobian(r.data(), 3, J.data(), 2);
  corr.applyResidual(r.data(), 3);
  CHECK(r.cwiseAbs().maxCoeff() == 0.0);
  CHECK(J.cwiseAbs().maxCoeff() == 0.0);

  // Near zero every kernel is the identity: r' = r and J' = J to first order in s.
  for (const auto& k : allKernels(1.0)) {
    Eigen::Vector3d small(1e-4, -2e-4, 3e-4);
    RowMat Js = RowMat::Ones(3, 2);
    auto c = k->correction(small.data(), 3);
    Eigen::Vector3d rs = small;
    c.applyJacobian(small.data(), 3, Js.data(), 2);
    c.applyResidual(rs.data(), 3);
    INFO(k->describe());
    CHECK((rs - small).cwiseAbs().maxCoeff() < 1e-10);  // rho' = 1 - O(s), s = 1.4e-7
    CHECK((Js - RowMat::Ones(3, 2)).cwiseAbs().maxCoeff() < 1e-6);
  }
}
