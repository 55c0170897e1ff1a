// Self-test of the generic Jacobian checker: it accepts a correct factor, rejects one wrong
// entry and names it, and reports a factor that refuses to evaluate.
#include <cmath>
#include <limits>
#include <vector>


#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using namespace raillomer;

// A small factor over a pose x0 and a 2-vector l0 with a known analytic Jacobian:
//   t = [v0, v1, v0 v1],  u = R^T (t - p)   (3),   r3 = v0^2 + sin(v1)   (1)
// Right perturbation: (R Exp(d))^T = Exp(-d) R^T, Exp(-d) u ~= u + [u]x d, so
//   du/ddp = -R^T, du/ddtheta = [u]x, du/dv = R^T dt/dv, dr3/dv = [2 v0, cos v1].
// corrupt_* injects one wrong Jacobian entry (block, row, col) += delta for the negative test;
// refuse_above makes evaluate() return false when v0 exceeds it; nan_above makes residual row 3
// NaN there instead.
class TestFactor final : public Factor {
 public:
  TestFactor() : Factor({X(0), L(0)}, {manifolds::pose(), manifolds::vector(2)}, 4) {}
  std::string name() const override { return "checker_test"; }

  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> p(parameters[0]);
    const Eigen::Map<const Eigen::Quaterniond> q(parameters[0] + 3);
    const Eigen::Map<const Eigen::Vector2d> v(parameters[1]);
    if (v[0] > refuse_above) return false;
    const double nan_term = v[0] > nan_above ? std::numeric_limits<double>::quiet_NaN() : 0.0;
    const Eigen::Matrix3d Rt = q.toRotationMatrix().transpose();
    const Eigen::Vector3d t(v[0], v[1], v[0] * v[1]);
    const Eigen::Vector3d u = Rt * (t - p);
    Eigen::Map<Eigen::Vector4d> r(residual);
    r.head<3>() = u;
    r[3] = v[0] * v[0] + std::sin(v[1]) + nan_term;
    if (jacobians) {
      if (jacobians[0]) {
        Eigen::Map<Eigen::Matrix<double, 4, 6, Eigen::RowMajor>> J(jacobians[0]);
        J.setZero();
        J.topLeftCorner<3, 3>() = -Rt;
        J.topRightCorner<3, 3>() = so3::hat<double>(u);
      }
      if (jacobians[1]) {
        Eigen::Map<Eigen::Matrix<double, 4, 2, Eigen::RowMajor>> J(jacobians[1]);
        Eigen::Matrix<double, 3, 2> dt;
        dt << 1.0, 0.0, 0.0, 1.0, v[1], v[0];
        J.topRows<3>() = Rt * dt;
        J(3, 0) = 2.0 * v[0];
        J(3, 1) = std::cos(v[1]);
      }
      if (corrupt_block >= 0 && jacobians[corrupt_block]) {
        const int cols = corrupt_block == 0 ? 6 : 2;
        jacobians[corrupt_block][corrupt_row * cols + corrupt_col] += corrupt_delta;
      }
    }
    return true;
  }

  int corrupt_block = -1, corrupt_row = 0, corrupt_col = 0;
  double corrupt_delta = 0.0;
  double refuse_above = 1e300;
  double nan_above = 1e300;  // residual row 3 becomes NaN (evaluate still returns true)
};

std::vector<Eigen::VectorXd> basePoint() {
  Eigen::VectorXd pose(7), l(2);
  pose << 1.0, -2.0, 0.5, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())).coeffs();
  l << 0.3, -0.8;
  return {pose, l};
}

// Tangent sigmas of the random points: 1 rad / 1 m on the pose (large rotations), 1 on l.
const std::vector<double> kSigmas{1.0, 1.0};
constexpr int kCount = 100;
constexpr std::uint64_t kSeed = 7;

}  // namespace

TEST_CASE("Checker accepts a correct Jacobian at 100 random points", "[graph][jacobian_checker]") {
  TestFactor f;
  const JacobianCheckReport report = checkJacobiansAtRandomPoints(f, basePoint(), kSigmas, kCount, kSeed);
  INFO(report.summary());
  REQUIRE(report.ok);
  REQUIRE(report.evaluated);
  REQUIRE(report.points == kCount);
  REQUIRE(report.blocks.size() == 2);
  REQUIRE(report.blocks[0].key == X(0));
  REQUIRE(report.blocks[1].key == L(0));
  // The checker's own accuracy: central differences on this smooth factor agree to ~1e-9
  // (h = 1e-6, residuals of order 1-10), well inside the 1e-6 default tolerance.
  REQUIRE(report.blocks[0].max_abs_error < 1e-7);
  REQUIRE(report.blocks[1].max_abs_error < 1e-7);
}

TEST_CASE("Checker rejects one wrong entry and names its block, row and column", "[graph][jacobian_checker]") {
  struct Corruption {
    int block, row, col;
    double delta;
  };
  // A large error, and one just 10x above the tolerance scale (1e-4 on entries of order one),
  // in each block, including a column that is exactly zero in the true Jacobian.
  const std::vector<Corruption> cases{{0, 1, 4, 0.5}, {0, 3, 2, 1e-4}, {1, 3, 1, -0.25}, {1, 0, 0, 2e-4}};
  for (const Corruption& c : cases) {
    TestFactor f;
    f.corrupt_block = c.block;
    f.corrupt_row = c.row;
    f.corrupt_col = c.col;
    f.corrupt_delta = c.delta;
    const JacobianCheckReport report = checkJacobiansAtRandomPoints(f, basePoint(), kSigmas, kCount, kSeed);
    INFO(report.summary());
    REQUIRE_FALSE(report.ok);
    REQUIRE(report.evaluated);
    REQUIRE(report.blocks.size() == 2);
    const BlockJacobianError& bad = report.blocks[c.block];
    const BlockJacobianError& good = report.blocks[1 - c.block];
    REQUIRE_FALSE(bad.ok);
    REQUIRE(good.ok);
    REQUIRE(bad.worst_row == c.row);
    REQUIRE(bad.worst_col == c.col);
    // The error it reports is the injected one (numeric error ~1e-9 on top).
    REQUIRE(bad.max_abs_error == Approx(std::abs(c.delta)).epsilon(1e-3));
    REQUIRE(bad.analytic - bad.numeric == Approx(c.delta).epsilon(1e-3));
    // The summary text names the wrong block's key.
    REQUIRE_THAT(report.summary(), Catch::Contains(keyString(f.key(c.block))) && Catch::Contains("WRONG"));
  }
}

TEST_CASE("Checker at one point works from Values and from raw pointers alike", "[graph][jacobian_checker]") {
  const auto base = basePoint();
  Values values;
  values.insert(X(0), base[0], manifolds::pose());
  values.insertVector(L(0), base[1]);
  TestFactor f;
  const JacobianCheckReport from_values = checkJacobians(f, values);
  INFO(from_values.summary());
  REQUIRE(from_values.ok);
  REQUIRE(from_values.points == 1);
  f.corrupt_block = 0;
  f.corrupt_row = 2;
  f.corrupt_col = 5;
  f.corrupt_delta = 0.1;
  const JacobianCheckReport bad = checkJacobians(f, {base[0].data(), base[1].data()});
  INFO(bad.summary());
  REQUIRE_FALSE(bad.ok);
  REQUIRE(bad.blocks[0].worst_row == 2);
  REQUIRE(bad.blocks[0].worst_col == 5);
}

TEST_CASE("Checker reports a factor that refuses to evaluate as not evaluated", "[graph][jacobian_checker]") {
  const auto base = basePoint();
  TestFactor f;
  SECTION("refuses at the linearization point") {
    f.refuse_above = base[1][0] - 0.1;
    const JacobianCheckReport report = checkJacobians(f, {base[0].data(), base[1].data()});
    INFO(report.summary());
    REQUIRE_FALSE(report.evaluated);
    REQUIRE_FALSE(report.ok);
    REQUIRE_THAT(report.summary(), Catch::Contains("refused"));
  }
  SECTION("refuses only at a perturbed point (within one step h)") {
    f.refuse_above = base[1][0] + 0.5e-6;  // x + h e_0 with h = 1e-6 crosses it
    const JacobianCheckReport report = checkJacobians(f, {base[0].data(), base[1].data()});
    INFO(report.summary());
    REQUIRE_FALSE(report.evaluated);
    REQUIRE_FALSE(report.ok);
  }
  SECTION("refuses at some of the random points") {
    f.refuse_above = base[1][0] + 1.0;  // one sigma: about 16% of the points
    const JacobianCheckReport report = checkJacobiansAtRandomPoints(f, base, kSigmas, kCount, kSeed);
    INFO(report.summary());
    REQUIRE_FALSE(report.evaluated);
    REQUIRE_FALSE(report.ok);
    REQUIRE(report.points == kCount);
  }
  SECTION("wrong number of parameter blocks") {
    const JacobianCheckReport report = checkJacobians(f, std::vector<const double*>{base[0].data()});
    REQUIRE_FALSE(report.evaluated);
    REQUIRE_FALSE(report.ok);
  }
}

TEST_CASE("Checker fails when the numeric Jacobian is not finite", "[graph][jacobian_checker]") {
  // A residual that turns NaN just beside the linearization point (x + h e_0 of block l0) while
  // the analytic Jacobian there is finite: NaN must not compare as "within tolerance".
  const auto base = basePoint();
  TestFactor f;
  f.nan_above = base[1][0] + 0.5e-6;
  const JacobianCheckReport report = checkJacobians(f, {base[0].data(), base[1].data()});
  INFO(report.summary());
  REQUIRE(report.evaluated);
  REQUIRE_FALSE(report.ok);
  REQUIRE_FALSE(report.blocks[1].ok);
  REQUIRE(report.blocks[1].worst_row == 3);
  REQUIRE(report.blocks[1].worst_col == 0);
  REQUIRE(report.blocks[0].ok);
}
