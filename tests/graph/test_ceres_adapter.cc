// The Ceres adapter: ambient Jacobians J_t * MinusJacobian(x) that Ceres maps back to the
// whitened tangent Jacobians, acceptance by Ceres' own GradientChecker with our manifolds, and
// robust kernels handed to Ceres as a LossFunction.
#include <cmath>
#include <memory>
#include <random>
#include <vector>

// Ceres headers bring glog, whose CHECK() macro replaces Catch's CHECK (a failure would abort
// instead of being reported): this file uses REQUIRE only.
#include <ceres/gradient_checker.h>

#include "raillomer/factors/between_pose.h"
#include "raillomer/factors/gnss_position.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using namespace raillomer;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Eigen::Isometry3d randomPose(std::mt19937_64& rng, double pos_sigma, double max_angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, max_angle);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = pos_sigma * Eigen::Vector3d(n(rng), n(rng), n(rng));
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  T.linear() = so3::exp<double>(Eigen::Vector3d(u(rng) * axis));
  return T;
}

Eigen::VectorXd ambientPose(const Eigen::Isometry3d& T) { return poseToAmbient(T); }

// A full (correlated) 6x6 covariance for the between factor: exercises the dense whitening.
Eigen::MatrixXd betweenCovariance() {
  Eigen::Matrix<double, 6, 6> A;
  A.setIdentity();
  A.diagonal() << 0.05, 0.05, 0.08, 0.01, 0.01, 0.02;
  A(0, 1) = 0.01;
  A(3, 5) = 0.004;
  A(1, 4) = -0.003;
  return A * A.transpose();
}

// A test factor with one pose block and one Euclidean block (the adapter's Euclidean shortcut):
// r = R^T (l - p), 3-D, with the Jacobians of the checker test.
class PointInBodyFactor final : public Factor {
 public:
  explicit PointInBodyFactor(NoiseModelPtr noise)
      : Factor({X(0), L(0)}, {manifolds::pose(), manifolds::vector(3)}, 3, std::move(noise)) {}
  std::string name() const override { return "point_in_body"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> p(parameters[0]);
    const Eigen::Map<const Eigen::Quaterniond> q(parameters[0] + 3);
    const Eigen::Map<const Eigen::Vector3d> l(parameters[1]);
    const Eigen::Matrix3d Rt = q.toRotationMatrix().transpose();
    const Eigen::Vector3d u = Rt * (l - p);
    Eigen::Map<Eigen::Vector3d>{residual} = u;
    if (jacobians && jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> J(jacobians[0]);
      J.leftCols<3>() = -Rt;
      J.rightCols<3>() = so3::hat<double>(u);
    }
    if (jacobians && jacobians[1]) Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>{jacobians[1]} = Rt;
    return true;
  }
};

std::vector<ManifoldPtr> manifoldsOf(const Factor& f) {
  std::vector<ManifoldPtr> m;
  for (int i = 0; i < f.numBlocks(); ++i) m.push_back(f.manifoldPtr(i));
  return m;
}

// A factor that wraps another and adds `delta` to one tangent Jacobian entry (negative test of
// Ceres' GradientChecker: it must see the error through our manifolds).
class CorruptedFactor final : public Factor {
 public:
  CorruptedFactor(std::shared_ptr<const Factor> inner, int block, int row, int col, double delta)
      : Factor(inner->keys(), manifoldsOf(*inner), inner->residualDim(), inner->noise()),
        inner_(std::move(inner)), block_(block), row_(row), col_(col), delta_(delta) {}
  std::string name() const override { return "corrupted_" + inner_->name(); }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override {
    if (!inner_->evaluate(parameters, residual, jacobians)) return false;
    if (jacobians && jacobians[block_]) jacobians[block_][row_ * tangentDim(block_) + col_] += delta_;
    return true;
  }

 private:
  std::shared_ptr<const Factor> inner_;
  int block_, row_, col_;
  double delta_;
};

// Evaluates the adapter (ambient Jacobians) and the factor (whitened tangent Jacobians) at
// `params` and checks J_ambient * PlusJacobian = J_tangent and equal residuals.
void checkAdapterAt(const Factor& f, const std::vector<const double*>& params) {
  const FactorCostFunction cost(std::shared_ptr<const Factor>(&f, [](const Factor*) {}));
  const int nr = f.residualDim();
  const int nb = f.numBlocks();
  REQUIRE(cost.num_residuals() == nr);
  REQUIRE(static_cast<int>(cost.parameter_block_sizes().size()) == nb);
  std::vector<RowMat> Ja(nb), Jt(nb);
  std::vector<double*> pa(nb), pt(nb);
  for (int i = 0; i < nb; ++i) {
    REQUIRE(cost.parameter_block_sizes()[i] == f.ambientDim(i));
    Ja[i].setConstant(nr, f.ambientDim(i), std::nan(""));
    Jt[i].setConstant(nr, f.tangentDim(i), std::nan(""));
    pa[i] = Ja[i].data();
    pt[i] = Jt[i].data();
  }
  Eigen::VectorXd ra(nr), rt(nr), r_nojac(nr);
  REQUIRE(cost.Evaluate(params.data(), ra.data(), pa.data()));
  REQUIRE(f.evaluateWhitened(params.data(), rt.data(), pt.data()));
  REQUIRE(cost.Evaluate(params.data(), r_nojac.data(), nullptr));
  // The same arithmetic on both sides: equal to round-off.
  REQUIRE((ra - rt).cwiseAbs().maxCoeff() < 1e-12 * (1.0 + rt.cwiseAbs().maxCoeff()));
  REQUIRE((r_nojac - rt).cwiseAbs().maxCoeff() < 1e-12 * (1.0 + rt.cwiseAbs().maxCoeff()));
  for (int i = 0; i < nb; ++i) {
    RowMat P(f.ambientDim(i), f.tangentDim(i));
    REQUIRE(f.manifold(i).PlusJacobian(params[i], P.data()));
    const RowMat recovered = Ja[i] * P;
    INFO("block " << i << "\nJ_ambient * PlusJacobian\n" << recovered << "\nwhitened J_tangent\n" << Jt[i]);
    // M P = I holds to ~1e-16, so the product differs from J_t by round-off on entries of
    // order |J_t| (up to ~1e3 after whitening): relative 1e-12.
    REQUIRE((recovered - Jt[i]).cwiseAbs().maxCoeff() < 1e-12 * (1.0 + Jt[i].cwiseAbs().maxCoeff()));
  }
  // Ceres asks for some blocks only (e.g. constant ones): the others are left untouched.
  for (int skip = 0; skip < nb; ++skip) {
    std::vector<RowMat> Jb(nb);
    std::vector<double*> pb(nb);
    for (int i = 0; i < nb; ++i) {
      Jb[i].setConstant(nr, f.ambientDim(i), 42.0);
      pb[i] = i == skip ? nullptr : Jb[i].data();
    }
    Eigen::VectorXd rb(nr);
    REQUIRE(cost.Evaluate(params.data(), rb.data(), pb.data()));
    REQUIRE((rb - rt).cwiseAbs().maxCoeff() < 1e-12 * (1.0 + rt.cwiseAbs().maxCoeff()));
    for (int i = 0; i < nb; ++i) {
      if (i == skip) continue;
      REQUIRE((Jb[i] - Ja[i]).cwiseAbs().maxCoeff() < 1e-12 * (1.0 + Ja[i].cwiseAbs().maxCoeff()));
    }
  }
}

// Runs ceres::GradientChecker with the factor's own manifolds; returns Probe's verdict.
bool ceresGradientCheck(const Factor& f, const std::vector<const double*>& params, std::string* log) {
  const FactorCostFunction cost(std::shared_ptr<const Factor>(&f, [](const Factor*) {}));
  std::vector<const ceres::Manifold*> manifolds;
  for (int i = 0; i < f.numBlocks(); ++i) manifolds.push_back(&f.manifold(i));
  ceres::NumericDiffOptions nd;  // central differences, relative step 1e-6 (Ceres default)
  ceres::GradientChecker checker(&cost, &manifolds, nd);
  ceres::GradientChecker::ProbeResults results;
  // Ceres compares the tangent ("local") Jacobians it derives from our ambient ones with its
  // own numeric ones, entry by entry, relative to the larger of the two. Its numeric
  // differences (default relative step 1e-6 of each ambient parameter) agree with the exact
  // Jacobian only to ~2e-6 relative on the quaternion columns (seen in its error log), so 1e-4
  // is the tightest safe precision; a wrong entry (negative test below) is off by ~5e-2.
  const bool ok = checker.Probe(params.data(), 1e-4, &results);
  *log = results.error_log;
  return ok;
}

}  // namespace

TEST_CASE("Adapter: GNSS ambient Jacobian times PlusJacobian is the whitened tangent Jacobian",
          "[graph][ceres_adapter]") {
  std::mt19937_64 rng(301);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Isometry3d T = randomPose(rng, 50.0, 3.0);
    const Eigen::Vector3d lever(n(rng), n(rng), 1.5 + n(rng));
    const Eigen::Vector3d z = T * lever + Eigen::Vector3d(n(rng), n(rng), n(rng));
    factors::GnssPositionFactor f(X(i), z, lever, NoiseModel::diagonal(Eigen::Vector3d(0.02, 0.02, 0.05)));
    const Eigen::VectorXd x = ambientPose(T);
    INFO("point " << i);
    checkAdapterAt(f, {x.data()});
  }
}

TEST_CASE("Adapter: between-pose ambient Jacobians times PlusJacobian are the whitened tangent Jacobians",
          "[graph][ceres_adapter]") {
  std::mt19937_64 rng(302);
  const auto noise = NoiseModel::covariance(betweenCovariance());
  for (int i = 0; i < 100; ++i) {
    const Eigen::Isometry3d Ti = randomPose(rng, 50.0, 3.0);
    const Eigen::Isometry3d Tj = randomPose(rng, 50.0, 3.0);
    const Eigen::Isometry3d Tm = Ti.inverse() * Tj * randomPose(rng, 0.5, 0.5);
    factors::BetweenPoseFactor f(X(0), X(1), Tm, noise);
    const Eigen::VectorXd xi = ambientPose(Ti), xj = ambientPose(Tj);
    INFO("point " << i);
    checkAdapterAt(f, {xi.data(), xj.data()});
  }
}

TEST_CASE("Adapter: Euclidean blocks pass straight through", "[graph][ceres_adapter]") {
  std::mt19937_64 rng(303);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Isometry3d T = randomPose(rng, 10.0, 3.0);
    const Eigen::VectorXd x = ambientPose(T);
    const Eigen::Vector3d l = randomPose(rng, 10.0, 0.0).translation();
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity() * 3.0;
    R(0, 2) = 1.0;  // dense whitening also reaches the Euclidean block
    PointInBodyFactor f(NoiseModel::sqrtInformation(R));
    checkAdapterAt(f, {x.data(), l.data()});
  }
}

TEST_CASE("Ceres' own GradientChecker accepts the adapter with our manifolds", "[graph][ceres_adapter]") {
  std::mt19937_64 rng(304);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Isometry3d Ti = randomPose(rng, 20.0, 3.0);
    const Eigen::Isometry3d Tj = randomPose(rng, 20.0, 3.0);
    const Eigen::Vector3d lever(n(rng), n(rng), n(rng));
    factors::GnssPositionFactor gnss(X(0), Ti * lever + Eigen::Vector3d(n(rng), n(rng), n(rng)), lever,
                                     NoiseModel::isotropic(3, 0.1));
    factors::BetweenPoseFactor between(X(0), X(1), Ti.inverse() * Tj * randomPose(rng, 0.3, 0.3),
                                       NoiseModel::covariance(betweenCovariance()));
    const Eigen::VectorXd xi = ambientPose(Ti), xj = ambientPose(Tj);
    std::string log;
    INFO("point " << i);
    {
      const bool ok = ceresGradientCheck(gnss, {xi.data()}, &log);
      INFO(log);
      REQUIRE(ok);
    }
    {
      const bool ok = ceresGradientCheck(between, {xi.data(), xj.data()}, &log);
      INFO(log);
      REQUIRE(ok);
    }
  }
}

TEST_CASE("Ceres' GradientChecker rejects a wrong tangent Jacobian seen through the adapter",
          "[graph][ceres_adapter]") {
  // Same check as above, negative: one corrupted rotation entry must be caught, which proves the
  // positive test is not vacuous (the ambient Jacobian really is compared, through PlusJacobian).
  const Eigen::Isometry3d Ti = Eigen::Translation3d(3, -1, 2) * Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitY());
  const Eigen::Isometry3d Tj = Eigen::Translation3d(5, 1, 2) * Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitX());
  // A non-exact measurement: at a zero residual some exact-zero entries come out as 1e-14
  // round-off on one side and 0 on the other, which Ceres' purely relative test flags.
  const Eigen::Isometry3d T_m =
      Ti.inverse() * Tj * Eigen::Translation3d(0.1, -0.2, 0.05) *
      Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 1, 0).normalized());
  auto between = std::make_shared<factors::BetweenPoseFactor>(X(0), X(1), T_m, NoiseModel::isotropic(6, 0.1));
  const CorruptedFactor bad(between, 1, 4, 4, 0.05);
  const Eigen::VectorXd xi = ambientPose(Ti), xj = ambientPose(Tj);
  std::string log;
  REQUIRE_FALSE(ceresGradientCheck(bad, {xi.data(), xj.data()}, &log));
  const bool good_ok = ceresGradientCheck(*between, {xi.data(), xj.data()}, &log);
  INFO(log);
  REQUIRE(good_ok);
}

TEST_CASE("Adapter hands a robust kernel to Ceres as a LossFunction", "[graph][ceres_adapter]") {
  const auto huber = RobustKernel::huber(0.5);
  factors::GnssPositionFactor robust_f(X(0), Eigen::Vector3d(1, 2, 3), Eigen::Vector3d::Zero(),
                                       NoiseModel::isotropic(3, 1.0), huber);
  factors::GnssPositionFactor plain_f(X(0), Eigen::Vector3d(1, 2, 3), Eigen::Vector3d::Zero(),
                                      NoiseModel::isotropic(3, 1.0));
  REQUIRE(lossFunctionFor(plain_f) == nullptr);
  std::unique_ptr<ceres::LossFunction> loss(lossFunctionFor(robust_f));
  REQUIRE(loss != nullptr);
  for (double s : {0.01, 0.2, 0.25, 1.0, 50.0}) {
    double a[3], b[3];
    loss->Evaluate(s, a);
    huber->evaluate(s, b);
    INFO("s = " << s);
    REQUIRE(a[0] == b[0]);
    REQUIRE(a[1] == b[1]);
    REQUIRE(a[2] == b[2]);
  }
}

TEST_CASE("A robust kernel changes the solve: Huber resists an outlier GNSS fix", "[graph][ceres_adapter]") {
  // One pose (rotation held by a between-prior chain is not needed: lever arm zero, so only the
  // position is observable; the rotation block is fixed by a constant second pose and a between
  // factor). Ten fixes at the truth +- 1 cm and one 20 m outlier. With squared loss the estimate
  // moves by 20/11 ~ 1.8 m; with Huber(3 sigma) the outlier's pull is capped, and the estimate
  // stays within a few cm. If the adapter dropped the LossFunction, both would move 1.8 m.
  const Eigen::Vector3d truth(10.0, -5.0, 2.0);
  auto build = [&](RobustKernelPtr kernel, Values& values) {
    FactorGraph graph;
    const auto noise = NoiseModel::isotropic(3, 0.01);
    const double offsets[10] = {0.01, -0.01, 0.005, -0.005, 0.0, 0.008, -0.008, 0.003, -0.003, 0.0};
    for (int k = 0; k < 10; ++k)
      graph.add(std::make_shared<factors::GnssPositionFactor>(X(0), truth + Eigen::Vector3d::Constant(offsets[k]),
                                                              Eigen::Vector3d::Zero(), noise, kernel));
    graph.add(std::make_shared<factors::GnssPositionFactor>(X(0), truth + Eigen::Vector3d(20.0, 0.0, 0.0),
                                                            Eigen::Vector3d::Zero(), noise, kernel));
    // Hold the rotation: a tight between factor to a constant anchor pose.
    Eigen::Isometry3d anchor = Eigen::Isometry3d::Identity();
    values.insertPose(X(1), anchor);
    values.setConstant(X(1), true);
    Eigen::Isometry3d T_1_0 = Eigen::Isometry3d::Identity();
    T_1_0.translation() = truth;
    graph.add(std::make_shared<factors::BetweenPoseFactor>(
        X(1), X(0), T_1_0, NoiseModel::diagonal((Eigen::VectorXd(6) << 1e3, 1e3, 1e3, 1e-3, 1e-3, 1e-3).finished())));
    Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
    start.translation() = truth + Eigen::Vector3d(0.3, -0.2, 0.1);
    values.insertPose(X(0), start);
    return graph;
  };
  SolverOptions opts;
  opts.linear_solver = LinearSolver::DenseQR;
  opts.max_iterations = 100;
  opts.function_tolerance = 1e-12;
  opts.parameter_tolerance = 1e-12;
  Values v_plain, v_huber;
  const FactorGraph g_plain = build(nullptr, v_plain);
  const FactorGraph g_huber = build(RobustKernel::huber(3.0), v_huber);
  const SolveSummary s_plain = g_plain.solve(v_plain, opts);
  const SolveSummary s_huber = g_huber.solve(v_huber, opts);
  INFO(s_plain.report << "\n" << s_huber.report);
  REQUIRE(s_plain.usable);
  REQUIRE(s_huber.usable);
  const double err_plain = (v_plain.pose(X(0)).translation() - truth).norm();
  const double err_huber = (v_huber.pose(X(0)).translation() - truth).norm();
  INFO("error without kernel " << err_plain << " m, with Huber " << err_huber << " m");
  // Squared loss: mean of the fixes, 20/11 m off in x (the +-cm offsets average to ~0).
  REQUIRE(err_plain == Approx(20.0 / 11.0).epsilon(0.01));
  // Huber: the outlier contributes a bounded gradient c sigma = 0.03 m-equivalent, split over 10
  // inliers -> ~3 mm; 5 cm is a loose bound that still separates the two outcomes by 35x.
  REQUIRE(err_huber < 0.05);
  // FactorGraph::cost applies the kernel as Ceres does: equal to Ceres' final cost.
  REQUIRE(g_huber.cost(v_huber) == Approx(s_huber.final_cost).epsilon(1e-9));
  REQUIRE(g_plain.cost(v_plain) == Approx(s_plain.final_cost).epsilon(1e-9));
}
