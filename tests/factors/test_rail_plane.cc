// Tests of the rail-track plane factor (factors/rail_plane.h, paper eq. 13-15).
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "autodiff_lidar.h"


#include "raillomer/factors/rail_plane.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/key.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "lidar_test_util.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using raillomer::test::pointInL;
using raillomer::test::randomPose;
using raillomer::test::randomVec;
using raillomer::test::rigExtrinsic;

using raillomer::FactorCostFunction;
using raillomer::NoiseModel;
using raillomer::Values;
using raillomer::factors::RailPlaneFactor;
using raillomer::keys::X;

const raillomer::Key kExtrinsic = raillomer::E(0);

// The vehicle advances ~2 m along x between scans with a small attitude change (a train).
Eigen::Isometry3d nextPose(std::mt19937_64& rng, const Eigen::Isometry3d& T_w_b0) {
  Eigen::Isometry3d rel = Eigen::Isometry3d::Identity();
  rel.linear() = raillomer::so3::exp<double>(randomVec(rng, 0.03));
  rel.translation() = Eigen::Vector3d(2.0, 0.0, 0.0) + randomVec(rng, 0.05);
  return T_w_b0 * rel;
}

struct Plane {
  Eigen::Vector3d n;
  double d;
};

// The plane (n_w, d_w) of W seen in the LiDAR frame of pose T_w_b.
Plane planeInL(const Eigen::Isometry3d& T_w_b, const Eigen::Isometry3d& T_b_l, const Plane& w) {
  Plane l;
  RailPlaneFactor::transformPlane((T_w_b * T_b_l).inverse(), w.n, w.d, &l.n, &l.d);
  return l;
}

// The track bed 1.8 m below the LiDAR of pose T_w_b, slightly tilted in L (cant, grade). The
// next scans' LiDAR stays on the same side of it (as on a real vehicle), which is what makes
// the d >= 0 canonicalization orient both detections alike.
Plane trackPlaneW(const Eigen::Isometry3d& T_w_b, const Eigen::Isometry3d& T_b_l) {
  const Eigen::Isometry3d T_w_l = T_w_b * T_b_l;
  Plane p;
  p.n = T_w_l.linear() * Eigen::Vector3d(0.02, -0.04, 1.0).normalized();
  p.d = -p.n.dot(T_w_l.translation() - 1.8 * p.n);
  return p;
}

raillomer::SolverOptions tightOptions() {
  raillomer::SolverOptions options;
  options.linear_solver = raillomer::LinearSolver::DenseQR;
  options.max_iterations = 50;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  return options;
}

}  // namespace

TEST_CASE("rail_plane transformPlane keeps points of the plane on the transformed plane", "[factors]") {
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Isometry3d T_a_b = randomPose(rng, 1.5, 10.0);
    const Eigen::Vector3d n_b = randomVec(rng, 1.0).normalized();
    const double d_b = 5.0 * randomVec(rng, 1.0).x();
    Eigen::Vector3d t = randomVec(rng, 4.0);
    const Eigen::Vector3d x_b = -d_b * n_b + t - n_b.dot(t) * n_b;  // on the plane
    Eigen::Vector3d n_a;
    double d_a = 0.0;
    RailPlaneFactor::transformPlane(T_a_b, n_b, d_b, &n_a, &d_a);
    // Coordinates ~10 m: rounding ~1e-14 m.
    CHECK(std::abs(n_a.dot(T_a_b * x_b) + d_a) < 1e-10);
    CHECK(n_a.norm() == Approx(1.0).margin(1e-12));
  }
}

TEST_CASE("rail_plane residual is zero for exact track planes and measures the normal angle", "[factors]") {
  std::mt19937_64 rng(32);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Isometry3d T0 = randomPose(rng, 1.0, 50.0);
    const Eigen::Isometry3d T1 = nextPose(rng, T0);
    const Plane w = trackPlaneW(T0, T_b_l);
    const Plane m0 = planeInL(T0, T_b_l, w), m1 = planeInL(T1, T_b_l, w);
    const auto x0 = raillomer::poseToAmbient(T0), x1 = raillomer::poseToAmbient(T1);
    const auto e = raillomer::poseToAmbient(T_b_l);
    const double* params[] = {x0.data(), x1.data(), e.data()};
    Eigen::Vector3d r;
    // Fixed and estimated extrinsic, and a measured plane given with the opposite sign (the
    // same plane; canonicalization makes it agree).
    const RailPlaneFactor fixed(X(0), X(1), m0.n, m0.d, m1.n, m1.d, T_b_l, NoiseModel::isotropic(3, 0.01));
    REQUIRE(fixed.evaluate(params, r.data(), nullptr));
    CHECK(r.norm() < 1e-10);  // ~50 m coordinates: rounding ~1e-14
    const RailPlaneFactor est(X(0), X(1), kExtrinsic, m0.n, m0.d, -m1.n, -m1.d, NoiseModel::isotropic(3, 0.01));
    REQUIRE(est.evaluate(params, r.data(), nullptr));
    CHECK(r.norm() < 1e-10);

    // Measured normal tilted by a known angle about an axis orthogonal to it: |r_n| is that
    // angle, r_d the offset change.
    const double angle = 0.001 + 0.3 * trial / 20.0;
    const Eigen::Vector3d axis = m1.n.cross(randomVec(rng, 1.0)).normalized();
    const Eigen::Vector3d n_tilt = raillomer::so3::exp<double>(Eigen::Vector3d(angle * axis)) * m1.n;
    const RailPlaneFactor tilted(X(0), X(1), m0.n, m0.d, n_tilt, m1.d + 0.02, T_b_l, NoiseModel::isotropic(3, 0.01));
    REQUIRE(tilted.evaluate(params, r.data(), nullptr));
    CHECK(r.head<2>().norm() == Approx(angle).margin(1e-12));
    CHECK(r[2] == Approx(-0.02).margin(1e-10));
    // The normal part is exactly the S^2 manifold's Minus(predicted, measured), with the
    // predicted normal from the composed transform T_L1_L0 = (T1 T_b_l)^-1 (T0 T_b_l).
    const Eigen::Vector3d y = ((T1 * T_b_l).inverse() * (T0 * T_b_l)).linear() * tilted.normalK();
    const Eigen::Vector3d x = tilted.normalK1();
    Eigen::Vector2d minus;
    raillomer::manifolds::unitVector()->Minus(y.data(), x.data(), minus.data());
    CHECK((r.head<2>() - minus).norm() < 1e-12);  // two routes to the same Log, rounding only
  }
}

namespace {

// A helicoid track: centreline radius R about W's z through the origin (R > 0 turns left, R < 0
// right), grade g (climb per metre of centreline arc), cant phi (the outer rail higher). The
// surface X(theta, u) = (R + u)(cos, sin, 0)(theta) + (0, 0, g R theta + u tan(phi) sgn(R))
// is invariant under the screw theta -> theta + a, z -> z + g R a.
struct Helicoid {
  double R, g, phi;
  Eigen::Vector3d point(double theta, double u) const {
    const double sgn = R > 0 ? 1.0 : -1.0;
    return Eigen::Vector3d((R + u) * std::cos(theta), (R + u) * std::sin(theta),
                           g * R * theta + u * std::tan(phi) * sgn);
  }
  Eigen::Vector3d normal(double theta, double u) const {  // unit, up
    const double sgn = R > 0 ? 1.0 : -1.0;
    const Eigen::Vector3d d_theta((R + u) * -std::sin(theta), (R + u) * std::cos(theta), g * R);
    const Eigen::Vector3d d_u(std::cos(theta), std::sin(theta), std::tan(phi) * sgn);
    Eigen::Vector3d n = d_u.cross(d_theta).normalized();
    return n.z() > 0 ? n : Eigen::Vector3d(-n);
  }
  // The body at centreline arc s: on the track frame (x along the centreline's tangent, z the
  // surface normal) 1 m above it, turned by a fixed set against it (the suspension's).
  Eigen::Isometry3d body(double s, const Eigen::Matrix3d& R_track_b) const {
    const double theta = s / R;
    const Eigen::Vector3d z = normal(theta, 0.0);
    const double sgn = R > 0 ? 1.0 : -1.0;
    const Eigen::Vector3d tangent = sgn * Eigen::Vector3d(-std::sin(theta), std::cos(theta), g * sgn);
    const Eigen::Vector3d x = (tangent - tangent.dot(z) * z).normalized();
    Eigen::Matrix3d R_w_track;
    R_w_track << x, z.cross(x), z;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R_w_track * R_track_b;
    T.translation() = point(theta, 0.0) + 1.0 * z;
    return T;
  }
};

// The tangent plane of the track at the point 8 m of arc ahead of the body and 0.1 m across,
// seen in L: the detection, and the rails' centroid it was fitted around.
Plane detection(const Helicoid& h, double s, const Eigen::Isometry3d& T_w_b, const Eigen::Isometry3d& T_b_l,
                Eigen::Vector3d* centroid_l) {
  const double theta = (s + 8.0) / h.R;
  const Eigen::Vector3d x_t = h.point(theta, 0.1), n_w = h.normal(theta, 0.1);
  const Eigen::Isometry3d T_w_l = T_w_b * T_b_l;
  *centroid_l = T_w_l.inverse() * x_t;
  return Plane{T_w_l.linear().transpose() * n_w, n_w.dot(T_w_l.translation() - x_t)};
}

}  // namespace

TEST_CASE("rail_plane carried along a canted curve: exact on a helicoid, held as one plane it is not",
          "[factors]") {
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  const Eigen::Vector3d forward_b = Eigen::Vector3d::UnitX();
  const Eigen::Matrix3d set = raillomer::so3::exp<double>(Eigen::Vector3d(0.005, -0.003, 0.002));
  struct Case {
    Helicoid h;
    double baseline_m;
  };
  // 450 m left and right curves with 120 mm cant on 1.5 m (80 mrad), a 10 per mille grade up
  // and down, the 7-frame pair at 21 m/s (15 m) and one frame (2.1 m).
  const double cant = std::atan2(0.12, 1.5);
  const std::vector<Case> cases = {{{450.0, 0.0, cant}, 15.0},  {{-450.0, 0.01, cant}, 15.0},
                                   {{450.0, -0.01, cant}, 15.0}, {{450.0, 0.01, cant}, 2.1},
                                   {{1200.0, 0.0, 0.05}, 15.0}};
  for (const Case& c : cases) {
    CAPTURE(c.h.R, c.h.g, c.baseline_m);
    const double s0 = 37.0, s1 = s0 + c.baseline_m;
    const Eigen::Isometry3d T0 = c.h.body(s0, set), T1 = c.h.body(s1, set);
    Eigen::Vector3d x_t0, x_t1;
    const Plane m0 = detection(c.h, s0, T0, T_b_l, &x_t0), m1 = detection(c.h, s1, T1, T_b_l, &x_t1);
    const auto x0 = raillomer::poseToAmbient(T0), x1 = raillomer::poseToAmbient(T1);
    const double* params[] = {x0.data(), x1.data()};
    Eigen::Vector3d r_held, r_carried;
    const RailPlaneFactor held(X(0), X(1), m0.n, m0.d, m1.n, m1.d, T_b_l, NoiseModel::isotropic(3, 1.0));
    REQUIRE(held.evaluate(params, r_held.data(), nullptr));
    const auto carried_plane = raillomer::factors::carryPlaneAlongCurve(m0.n, m0.d, x_t0, T0, T1, T_b_l, forward_b);
    const RailPlaneFactor carried(X(0), X(1), carried_plane.n_l, carried_plane.d_l, m1.n, m1.d, T_b_l,
                                  NoiseModel::isotropic(3, 1.0));
    REQUIRE(carried.evaluate(params, r_carried.data(), nullptr));
    // The screw model is exact here: rounding of ~500 m coordinates, ~1e-13 m.
    CHECK(r_carried.norm() < 1e-9);
    // Held as one plane: off by the angle dpsi * sin(cant), 2.7 mrad over 15 m of the 450 m curve
    // (2 %: the grade's and the set's share). The offset is off by sin(cant) times how far the
    // LiDAR at k+1 is across the tangent of the track where scan k's plane was fitted: (L^2 / 2R)
    // less the centroid's lever dpsi * 8 m, which undo each other in part (2.6-5.3 mm here).
    const double dpsi = c.baseline_m / std::fabs(c.h.R);
    CHECK(r_held.head<2>().norm() == Approx(dpsi * std::sin(c.h.phi)).epsilon(0.02));
    if (c.baseline_m > 10.0 && std::fabs(c.h.R) < 500.0) CHECK(std::fabs(r_held[2]) > 0.002);
  }
}

TEST_CASE("rail_plane carried along a straight is scan k's own plane, for any grade, cant and travel",
          "[factors]") {
  std::mt19937_64 rng(41);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  for (int trial = 0; trial < 20; ++trial) {
    // Same heading (a straight), any roll and pitch of each pose, any travel.
    const double yaw = 3.0 * randomVec(rng, 1.0).x();
    auto pose = [&](const Eigen::Vector3d& p) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(0.05 * randomVec(rng, 1.0).x(), Eigen::Vector3d::UnitY()) *
                    Eigen::AngleAxisd(0.08 * randomVec(rng, 1.0).x(), Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
      T.translation() = p;
      return T;
    };
    const Eigen::Isometry3d T0 = pose(randomVec(rng, 50.0));
    const Eigen::Isometry3d T1 = pose(T0.translation() + randomVec(rng, 20.0));
    const Eigen::Vector3d n = Eigen::Vector3d(0.02, -0.04, 1.0).normalized();
    const double d = 1.8;
    // The detection's sign is canonicalized first, as the factor does.
    const double sign = trial % 2 == 0 ? 1.0 : -1.0;
    const auto out = raillomer::factors::carryPlaneAlongCurve(sign * n, sign * d, randomVec(rng, 10.0), T0, T1,
                                                              T_b_l, Eigen::Vector3d::UnitX());
    // Rounding of ~70 m coordinates.
    CHECK((out.n_l - n).norm() < 1e-12);
    CHECK(out.d_l == Approx(d).margin(1e-10));
  }
  CHECK_THROWS_AS(raillomer::factors::carryPlaneAlongCurve(Eigen::Vector3d::Zero(), 1.0, Eigen::Vector3d::Zero(),
                                                           Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(),
                                                           T_b_l, Eigen::Vector3d::UnitX()),
                  std::invalid_argument);
}

TEST_CASE("rail_plane analytic Jacobians match central differences at random points", "[factors]") {
  std::mt19937_64 rng(33);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  int points = 0;
  // Base configurations: generic (random attitude, incl. large rotations), a plane whose normal
  // points along -z in L (the other Householder branch), and an exact match (zero residual,
  // the small-angle branch at the base point).
  for (int config = 0; config < 6; ++config) {
    const Eigen::Isometry3d T0 = randomPose(rng, config < 3 ? 2.0 : 0.2, 20.0);
    const Eigen::Isometry3d T1 = nextPose(rng, T0);
    Plane m0, m1;
    if (config == 4) {
      m0 = {Eigen::Vector3d(0.05, 0.0, -1.0).normalized(), 1.7};
      m1 = {Eigen::Vector3d(-0.02, 0.03, -1.0).normalized(), 1.75};
    } else {
      const Plane w = trackPlaneW(T0, T_b_l);
      m0 = planeInL(T0, T_b_l, w);
      m1 = planeInL(T1, T_b_l, w);
      if (config != 5) {
        m1.n = (m1.n + randomVec(rng, 0.05)).normalized();
        m1.d += 0.05;
      }
    }
    const RailPlaneFactor fixed(X(0), X(1), m0.n, m0.d, m1.n, m1.d, T_b_l, NoiseModel::isotropic(3, 0.01));
    const RailPlaneFactor est(X(0), X(1), kExtrinsic, m0.n, m0.d, m1.n, m1.d, NoiseModel::isotropic(3, 0.01));
    const Eigen::VectorXd x0 = raillomer::poseToAmbient(T0), x1 = raillomer::poseToAmbient(T1);
    const Eigen::VectorXd e = raillomer::poseToAmbient(T_b_l);
    if (config == 5) {
      const auto r0 = raillomer::checkJacobians(fixed, {x0.data(), x1.data()});
      INFO(r0.summary());
      REQUIRE(r0.ok);
    }
    // Tangent sigma 0.02 (small) and 0.4 rad (relative rotations up to ~1 rad between scans,
    // far beyond a train's but still short of the antipodal singularity of the S^2 Log).
    for (double sigma : {0.02, 0.4}) {
      const auto r1 = raillomer::checkJacobiansAtRandomPoints(fixed, {x0, x1}, {sigma, sigma}, 10, 500 + points);
      INFO(r1.summary());
      REQUIRE(r1.ok);
      const auto r2 =
          raillomer::checkJacobiansAtRandomPoints(est, {x0, x1, e}, {sigma, sigma, sigma}, 10, 600 + points);
      INFO(r2.summary());
      REQUIRE(r2.ok);
      points += r1.points;
    }
  }
  CHECK(points >= 120);  // 6 configurations x 2 sigmas x 10 points per variant
}

TEST_CASE("rail_plane rejects a zero normal", "[factors]") {
  CHECK_THROWS_AS(RailPlaneFactor(X(0), X(1), Eigen::Vector3d::Zero(), 1.0, Eigen::Vector3d::UnitZ(), 1.0,
                                  Eigen::Isometry3d::Identity(), NoiseModel::isotropic(3, 0.01)),
                  std::invalid_argument);
}

// One physical track plane constrains 3 of the 6 DoF of the relative pose (2 tilts and the
// height); three planes of independent normals (track bed, a platform wall, a tunnel wall)
// make the relative pose fully observable, so a solve of x1 with x0 held fixed is well posed.
TEST_CASE("rail_plane solve recovers the second pose from three planes", "[factors]") {
  std::mt19937_64 rng(34);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  const Eigen::Isometry3d T0 = randomPose(rng, 0.3, 20.0);
  const Eigen::Isometry3d T1 = nextPose(rng, T0);
  std::vector<Plane> planes_w = {trackPlaneW(T0, T_b_l)};
  for (const Eigen::Vector3d& n_b : {Eigen::Vector3d(0.1, 1.0, 0.05), Eigen::Vector3d(1.0, -0.2, 0.1)}) {
    Plane p;
    p.n = (T0.linear() * n_b).normalized();
    p.d = -p.n.dot(T0.translation() + 6.0 * p.n);
    planes_w.push_back(p);
  }
  raillomer::FactorGraph graph;
  for (const Plane& w : planes_w) {
    const Plane m0 = planeInL(T0, T_b_l, w), m1 = planeInL(T1, T_b_l, w);
    graph.add(std::make_shared<RailPlaneFactor>(X(0), X(1), m0.n, m0.d, m1.n, m1.d, T_b_l,
                                                NoiseModel::diagonal(Eigen::Vector3d(0.005, 0.005, 0.02))));
  }
  Values values;
  values.insertPose(X(0), T0);
  values.setConstant(X(0), true);
  Eigen::Isometry3d start = T1;
  start.translation() += Eigen::Vector3d(0.2, -0.15, 0.1);
  start.linear() = start.linear() * raillomer::so3::exp<double>(Eigen::Vector3d(0.04, -0.03, 0.05));
  values.insertPose(X(1), start);
  const auto summary = graph.solve(values, tightOptions());
  INFO(summary.report);
  REQUIRE(summary.usable);
  const Eigen::Isometry3d est = values.pose(X(1));
  // Noise-free: the optimum is the truth; 1e-8 (m, rad) allows for the stopping tolerances.
  CHECK((est.translation() - T1.translation()).norm() < 1e-8);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T1.linear().transpose() * est.linear())).norm() < 1e-8);
}

// With the poses known, T_L1_L0 = T_b_l^-1 T_b1_b0 T_b_l is hand-eye calibration: three motions
// with different rotation axes determine T_b_l.
TEST_CASE("rail_plane solve recovers the extrinsic from known poses", "[factors]") {
  std::mt19937_64 rng(35);
  const Eigen::Isometry3d T_b_l = rigExtrinsic();
  raillomer::FactorGraph graph;
  Values values;
  const Eigen::Vector3d axes[] = {Eigen::Vector3d(0.3, 0, 0), Eigen::Vector3d(0, 0.3, 0), Eigen::Vector3d(0, 0, 0.3)};
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d T0 = randomPose(rng, 0.3, 20.0);
    Eigen::Isometry3d rel = Eigen::Isometry3d::Identity();
    rel.linear() = raillomer::so3::exp<double>(axes[k]);
    rel.translation() = Eigen::Vector3d(2.0, 0.3, 0.1);
    const Eigen::Isometry3d T1 = T0 * rel;
    values.insertPose(X(2 * k), T0);
    values.insertPose(X(2 * k + 1), T1);
    values.setConstant(X(2 * k), true);
    values.setConstant(X(2 * k + 1), true);
    for (const Eigen::Vector3d& n_b :
         {Eigen::Vector3d(0.02, 0.01, 1.0), Eigen::Vector3d(0.1, 1.0, 0.05), Eigen::Vector3d(1.0, -0.2, 0.1)}) {
      Plane w;
      w.n = (T0.linear() * n_b).normalized();
      w.d = -w.n.dot(T0.translation() - 4.0 * w.n);
      const Plane m0 = planeInL(T0, T_b_l, w), m1 = planeInL(T1, T_b_l, w);
      graph.add(std::make_shared<RailPlaneFactor>(X(2 * k), X(2 * k + 1), kExtrinsic, m0.n, m0.d, m1.n, m1.d,
                                                  NoiseModel::isotropic(3, 0.01)));
    }
  }
  Eigen::Isometry3d start = T_b_l;
  start.translation() += Eigen::Vector3d(-0.1, 0.1, 0.05);
  start.linear() = start.linear() * raillomer::so3::exp<double>(Eigen::Vector3d(-0.03, 0.02, 0.05));
  values.insertPose(kExtrinsic, start);
  const auto summary = graph.solve(values, tightOptions());
  INFO(summary.report);
  REQUIRE(summary.usable);
  const Eigen::Isometry3d est = values.pose(kExtrinsic);
  CHECK((est.translation() - T_b_l.translation()).norm() < 1e-8);
  CHECK(raillomer::so3::log<double>(Eigen::Matrix3d(T_b_l.linear().transpose() * est.linear())).norm() < 1e-8);
}

TEST_CASE("rail_plane AutoDiff reference equals the analytic factor", "[factors]") {
  std::mt19937_64 rng(36);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Isometry3d T_b_l = randomPose(rng, 0.3, 1.0);
    const Eigen::Isometry3d T0 = randomPose(rng, 1.5, 20.0);
    const Eigen::Isometry3d T1 = nextPose(rng, T0);
    const Plane w = trackPlaneW(T0, T_b_l);
    const Plane m0 = planeInL(T0, T_b_l, w);
    Plane m1 = planeInL(T1, T_b_l, w);
    m1.n = (m1.n + randomVec(rng, 0.05)).normalized();
    m1.d += 0.03;
    const auto noise = NoiseModel::diagonal(Eigen::Vector3d(0.005, 0.005, 0.02));
    for (bool extrinsic : {false, true}) {
      std::shared_ptr<RailPlaneFactor> f =
          extrinsic ? std::make_shared<RailPlaneFactor>(X(0), X(1), kExtrinsic, m0.n, m0.d, m1.n, m1.d, noise)
                    : std::make_shared<RailPlaneFactor>(X(0), X(1), m0.n, m0.d, m1.n, m1.d, T_b_l, noise);
      const FactorCostFunction analytic(f);
      std::unique_ptr<ceres::CostFunction> autodiff(raillomer::bench::makeAutoDiff(*f));
      const Eigen::Matrix<double, 7, 1> x0 = raillomer::poseToAmbient(T0), x1 = raillomer::poseToAmbient(T1);
      const Eigen::Matrix<double, 7, 1> e = raillomer::poseToAmbient(T_b_l);
      const double* params[] = {x0.data(), x1.data(), e.data()};
      Eigen::Matrix<double, 3, 7, Eigen::RowMajor> Ja[3], Jd[3];
      double* ja[] = {Ja[0].data(), Ja[1].data(), Ja[2].data()};
      double* jd[] = {Jd[0].data(), Jd[1].data(), Jd[2].data()};
      Eigen::Vector3d ra, rd;
      REQUIRE(analytic.Evaluate(params, ra.data(), ja));
      REQUIRE(autodiff->Evaluate(params, rd.data(), jd));
      // Whitened residuals ~1e1: reordered arithmetic agrees to ~1e-13.
      CHECK((ra - rd).norm() < 1e-10);
      for (int b = 0; b < f->numBlocks(); ++b) {
        Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
        f->manifold(b).PlusJacobian(params[b], P.data());
        // Whitened Jacobian entries up to ~1e4 (50 m lever / 0.005 rad): 1e-7 absolute.
        CHECK((Ja[b] * P - Jd[b] * P).cwiseAbs().maxCoeff() < 1e-7);
      }
    }
  }
}
