#pragma once
// Helpers shared by the factor tests' small solves and AutoDiff comparisons.
#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <ceres/cost_function.h>

#include "raillomer/factors/between_pose.h"
#include "raillomer/factors/gnss_position.h"
#include "raillomer/graph/factor.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/key.h"
#include "raillomer/graph/noise_model.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/solver_options.h"
#include "raillomer/graph/values.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace raillomer::test {

// Settings for a solve of exact measurements, run to ~1e-9 of the optimum (dense QR, up to 50
// LM iterations, tolerances far below what the checks need).
inline SolverOptions exactSolveOptions() {
  SolverOptions o;
  o.linear_solver = LinearSolver::DenseQR;
  o.max_iterations = 50;
  o.function_tolerance = 1e-14;
  o.gradient_tolerance = 1e-14;
  o.parameter_tolerance = 1e-12;
  return o;
}

// The generic Jacobian checker on a factor of the one pose block `key`, at 100 random points
// around `base` (tangent sigma `rot_sigma` for every component), default tolerances.
inline void requirePoseJacobiansPass(const Factor& f, Key key, const Eigen::Isometry3d& base, double rot_sigma,
                                     std::uint64_t seed) {
  const JacobianCheckReport report =
      checkJacobiansAtRandomPoints(f, {Eigen::VectorXd(poseToAmbient(base))}, {rot_sigma}, 100, seed);
  INFO("sigma " << rot_sigma << "\n" << report.summary());
  REQUIRE(report.ok);
  REQUIRE(report.points == 100);
  REQUIRE(report.blocks.size() == 1);
  REQUIRE(report.blocks[0].key == key);
}

// The residual of a 1-row factor on one pose block at T (no Jacobians).
inline double scalarResidualAt(const Factor& f, const Eigen::Isometry3d& T) {
  const Eigen::Matrix<double, 7, 1> x = poseToAmbient(T);
  const double* params[] = {x.data()};
  double r = NAN;
  REQUIRE(f.evaluate(params, &r, nullptr));
  return r;
}

// A small solve of exact measurements in which the factor under test fixes a direction that the
// others leave free. The graph over the poses X(0..n-1) of `truth`: exact BetweenPoseFactors along
// the chain (sigma 0.05), exact GNSS positions (sigma 0.02 m) of the states where gnss_at(i), and,
// in the first solve only, factor(i) on every state; each solve starts from start(i). With the
// factor the optimum is the truth, reached to ~1e-9 (checked to 1e-6 m and rad); without it the
// free direction keeps the start's error (> 1e-3 rad on some pose; the LM damping keeps the step
// finite, so the solve still ends).
inline void requireFactorFixesTheFreeDirection(const std::vector<Eigen::Isometry3d>& truth,
                                               const std::function<bool(int)>& gnss_at,
                                               const std::function<FactorPtr(int)>& factor,
                                               const std::function<Eigen::Isometry3d(int)>& start) {
  auto solve = [&](bool with_factor, Values* v) {
    FactorGraph g;
    for (int i = 0; i < static_cast<int>(truth.size()); ++i) {
      if (gnss_at(i))
        g.add(std::make_shared<factors::GnssPositionFactor>(X(i), truth[i].translation(), Eigen::Vector3d::Zero(),
                                                            NoiseModel::isotropic(3, 0.02)));
      if (with_factor) g.add(factor(i));
      if (i > 0)
        g.add(std::make_shared<factors::BetweenPoseFactor>(X(i - 1), X(i), truth[i - 1].inverse() * truth[i],
                                                           NoiseModel::isotropic(6, 0.05)));
      v->insertPose(X(i), start(i));
    }
    return g.solve(*v, exactSolveOptions());
  };
  auto rotationError = [](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    return so3::log<double>(Eigen::Matrix3d(a.linear().transpose() * b.linear())).norm();
  };
  Values v;
  const SolveSummary s = solve(true, &v);
  INFO(s.report);
  REQUIRE(s.usable);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    INFO("pose " << i);
    REQUIRE((v.pose(X(i)).translation() - truth[i].translation()).norm() < 1e-6);  // m
    REQUIRE(rotationError(v.pose(X(i)), truth[i]) < 1e-6);                        // rad
  }
  Values w;
  solve(false, &w);
  double worst = 0.0;
  for (std::size_t i = 0; i < truth.size(); ++i) worst = std::max(worst, rotationError(w.pose(X(i)), truth[i]));
  REQUIRE(worst > 1e-3);
}

// Residual and ambient Jacobian of two cost functions of one pose block (7 ambient) with `Rows`
// rows agree to `rel` relative to their size (same arithmetic up to the order of operations).
template <int Rows>
void requireSameOnPose(const ceres::CostFunction& analytic, const ceres::CostFunction& autodiff,
                       const Eigen::Matrix<double, 7, 1>& x, double rel = 1e-10) {
  const double* params[] = {x.data()};
  Eigen::Matrix<double, Rows, 1> ra, rd;
  Eigen::Matrix<double, Rows, 7, Eigen::RowMajor> Ja, Jd;  // Ceres: row-major
  double* ja[] = {Ja.data()};
  double* jd[] = {Jd.data()};
  REQUIRE(analytic.Evaluate(params, ra.data(), ja));
  REQUIRE(autodiff.Evaluate(params, rd.data(), jd));
  INFO("analytic " << Ja << "\nautodiff " << Jd);
  REQUIRE((ra - rd).cwiseAbs().maxCoeff() < rel * (1.0 + rd.cwiseAbs().maxCoeff()));
  REQUIRE((Ja - Jd).cwiseAbs().maxCoeff() < rel * (1.0 + Jd.cwiseAbs().maxCoeff()));
}

}  // namespace raillomer::test
