// Degeneracy of the LiDAR-only information: plane features of a synthetic tunnel (smooth arch
// and track bed) leave exactly the translation along its axis unconstrained; a box room
// constrains all six directions; a bare cylinder seen from its axis also loses the roll about it.
// Normals are fitted to the scan points around each feature (as a map would), not taken from
// the scene, so the unconstrained eigenvalue is small, not exactly zero.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "raillomer/factors/lidar_plane.h"
#include "raillomer/graph/errors.h"
#include "raillomer/graph/noise_model.h"
#include "raillomer/graph/values.h"
#include "raillomer/lidar/degeneracy.h"
#include "raillomer/lidar/features.h"
#include "raillomer/lidar/preprocess.h"
#include "synthetic_scans.h"
#include "raillomer_catch.h"

using namespace raillomer;
using namespace raillomer::lidar;
namespace lt = raillomer::lidar::test;

namespace {

struct PlaneObs {
  Eigen::Vector3d p, n;
};

// Plane features of a static scan from the origin, each with the normal of the scan points
// within 0.5 m (PCA; 0.5 m holds ~100 points at 10-20 m, enough for a 2 cm-noise normal).
std::vector<PlaneObs> planeObservations(const lt::Scene& scene) {
  lt::ScanConfig c;
  c.range_noise_m = 0.02;
  c.seed = 11;
  const PreprocessedFrame pre =
      preprocess(lt::scan(scene, lt::staticPose(Eigen::Isometry3d::Identity()), 0.0, c), PreprocessConfig{});
  const FeatureSet f = extractFeatures(pre, lt::featureConfig());
  std::vector<PlaneObs> out;
  const double r2 = 0.5 * 0.5;
  for (const auto& q : f.planes_l) {
    const Eigen::Vector3d p = q.cast<double>();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    int n = 0;
    for (const auto& s : pre.points) {
      const Eigen::Vector3d x(s.x, s.y, s.z);
      if ((x - p).squaredNorm() > r2) continue;
      mean += x;
      S += x * x.transpose();
      ++n;
    }
    if (n < 10) continue;
    mean /= n;
    const Eigen::Matrix3d cov = S / n - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    out.push_back({p, es.eigenvectors().col(0)});
  }
  return out;
}

DegeneracyReport analyze(const std::vector<PlaneObs>& obs, const DegeneracyConfig& cfg, Matrix6d* H = nullptr) {
  PoseInformation info;
  for (const PlaneObs& o : obs) info.addPlanePoint(o.n, Eigen::Matrix3d::Identity(), o.p);
  if (H) *H = info.matrix();
  return analyzeDegeneracy(info.matrix(), cfg);
}

void print(const char* what, std::size_t n, const DegeneracyReport& r) {
  char line[300];
  std::snprintf(line, sizeof line, "%s: %zu plane features, eigenvalues %.3g %.3g %.3g %.3g %.3g %.3g, degenerate %d",
                what, n, r.eigenvalues[0], r.eigenvalues[1], r.eigenvalues[2], r.eigenvalues[3], r.eigenvalues[4],
                r.eigenvalues[5], r.num_degenerate);
  WARN(line);
  std::snprintf(line, sizeof line, "%s: relative eigenvalues %.2e %.2e %.2e %.2e %.2e %.2e", what,
                r.relative_eigenvalues[0], r.relative_eigenvalues[1], r.relative_eigenvalues[2],
                r.relative_eigenvalues[3], r.relative_eigenvalues[4], r.relative_eigenvalues[5]);
  WARN(line);
}

Vector6d unit(int i) {
  Vector6d e = Vector6d::Zero();
  e[i] = 1.0;
  return e;
}

}  // namespace

TEST_CASE("tunnel features are degenerate along the axis and nowhere else", "[lidar][degeneracy]") {
  const std::vector<PlaneObs> obs = planeObservations(lt::tunnel(true));
  REQUIRE(obs.size() > 300u);
  const DegeneracyConfig cfg;  // relative threshold 0.01, rotation length 10 m
  const DegeneracyReport r = analyze(obs, cfg);
  print("tunnel with track bed", obs.size(), r);
  REQUIRE(r.num_degenerate == 1);
  CHECK(r.degenerate[0]);
  // The weakest direction is translation along the axis: |cos| to e_x above 0.99 (~8 deg).
  CHECK(std::fabs(r.eigenvectors.col(0).dot(unit(0))) > 0.99);
  // Nowhere else: the next direction is well above the threshold (it is constrained by the
  // track bed or the walls: several % of the features), the axis an order of magnitude below.
  CHECK(r.relative_eigenvalues[1] > 2 * cfg.min_relative_eigenvalue);
  CHECK(r.relative_eigenvalues[0] < 0.2 * cfg.min_relative_eigenvalue);
  CHECK(r.relative_eigenvalues[1] > 10 * r.relative_eigenvalues[0]);
  // Motion along the track lies in the degenerate subspace; across it does not.
  CHECK(r.degenerateFraction(unit(0)) > 0.99);
  CHECK(r.degenerateFraction(unit(1)) < 0.1);
  CHECK(r.degenerateFraction(unit(5)) < 0.1);
  // Zhang's remapping removes the along-track part of an update and keeps the rest. Not
  // exactly: the degenerate eigenvector is within ~2 deg of e_x but carries ~3 % of vertical
  // translation and (scaled by l = 10 m) rotation, so an update across the track loses up to
  // ~10 % of its norm; along the track it keeps < 5 %.
  CHECK(r.projectUpdate(unit(0)).norm() < 0.05);
  Vector6d dx;
  dx << 0.0, 0.1, -0.05, 0.01, 0.02, -0.03;
  CHECK((r.projectUpdate(dx) - dx).norm() < 0.1 * dx.norm());
  const Vector6d once = r.projectUpdate(dx + 0.7 * unit(0));
  CHECK((r.projectUpdate(once) - once).norm() < 1e-12);  // a projection: idempotent
}

TEST_CASE("a box room is not degenerate", "[lidar][degeneracy]") {
  const std::vector<PlaneObs> obs = planeObservations(lt::boxRoom());
  REQUIRE(obs.size() > 300u);
  const DegeneracyConfig cfg;
  const DegeneracyReport r = analyze(obs, cfg);
  print("box room", obs.size(), r);
  CHECK(r.num_degenerate == 0);
  CHECK_FALSE(r.isDegenerate());
  CHECK(r.relative_eigenvalues[0] > cfg.min_relative_eigenvalue);
  CHECK((r.projection - Matrix6d::Identity()).norm() < 1e-9);
  CHECK(std::isfinite(r.conditionNumber()));
}

TEST_CASE("a bare cylinder seen from its axis also leaves the roll about the axis weak", "[lidar][degeneracy]") {
  const std::vector<PlaneObs> obs = planeObservations(lt::tunnel(false, 0.0));
  REQUIRE(obs.size() > 300u);
  Matrix6d H;
  const DegeneracyReport r = analyze(obs, DegeneracyConfig{}, &H);
  print("bare cylinder, sensor on axis", obs.size(), r);
  CHECK(r.degenerate[0]);
  CHECK(std::fabs(r.eigenvectors.col(0).dot(unit(0))) > 0.99);
  // Roll about the axis moves every point along the wall (p x n has no axial part for a radial
  // normal): its information is a small fraction of pitch's and yaw's (noise in the fitted
  // normals is all that it sees). 0.05: an order of magnitude below what it is for pitch/yaw.
  CHECK(H(3, 3) < 0.05 * std::min(H(4, 4), H(5, 5)));
}

TEST_CASE("information from LiDAR plane factors equals the accumulated plane rows", "[lidar][degeneracy]") {
  const std::vector<PlaneObs> obs = planeObservations(lt::tunnel(true));
  // A pose away from identity: the rows are [n^T, -n^T R [p_b]x] with p_b in B.
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
  T_w_b.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, -0.1, 1.0).normalized()).toRotationMatrix();
  T_w_b.translation() = Eigen::Vector3d(100.0, -20.0, 3.0);
  Eigen::Isometry3d T_b_l = Eigen::Isometry3d::Identity();
  T_b_l.translation() = Eigen::Vector3d(1.0, 0.0, 0.5);
  Values values;
  values.insertPose(X(0), T_w_b);
  const double sigma = 0.05;
  std::vector<FactorPtr> factors;
  PoseInformation rows;
  const Eigen::Isometry3d T_w_l = T_w_b * T_b_l;
  for (const PlaneObs& o : obs) {
    const Eigen::Vector3d n_w = T_w_l.linear() * o.n, p_w = T_w_l * o.p;
    factors.push_back(std::make_shared<factors::LidarPlaneFactor>(X(0), o.p, n_w, -n_w.dot(p_w), T_b_l,
                                                                  NoiseModel::isotropic(1, sigma)));
    rows.addPlanePoint(n_w, T_w_b.linear(), T_b_l * o.p, 1.0 / (sigma * sigma));
  }
  PoseInformation from_factors;
  CHECK(from_factors.addFactors(factors, X(0), values) == obs.size());
  CHECK(from_factors.rows() == obs.size());
  // Same sums in a different order: equal to double rounding relative to the largest entry.
  CHECK((from_factors.matrix() - rows.matrix()).norm() < 1e-9 * rows.matrix().norm());
  // The relative test is invariant to whitening and to the pose: the answer is the one of the
  // unwhitened scan at identity, one direction along the (rotated) axis.
  const DegeneracyConfig cfg;
  const DegeneracyReport r = analyzeDegeneracy(from_factors.matrix(), cfg);
  REQUIRE(r.num_degenerate == 1);
  const Eigen::Vector3d axis_w = T_w_l.linear() * Eigen::Vector3d::UnitX();
  CHECK(std::fabs(r.eigenvectors.col(0).head<3>().dot(axis_w)) > 0.99);
}

TEST_CASE("rotation length scale changes the units, not the degenerate direction", "[lidar][degeneracy]") {
  const std::vector<PlaneObs> obs = planeObservations(lt::tunnel(true));
  Matrix6d H;
  analyze(obs, DegeneracyConfig{}, &H);
  DegeneracyConfig cfg;
  cfg.rotation_length_scale_m = 5.0;
  const DegeneracyReport r = analyzeDegeneracy(H, cfg);
  REQUIRE(r.num_degenerate == 1);
  CHECK(std::fabs(r.eigenvectors.col(0).dot(unit(0))) > 0.99);
  // The projection still removes the degenerate direction and keeps a well-constrained one.
  CHECK(r.projectUpdate(unit(0)).norm() < 0.05);
  CHECK((r.projectUpdate(unit(1)) - unit(1)).norm() < 0.05);
  cfg.rotation_length_scale_m = 0.0;
  CHECK_THROWS_AS(cfg.validate(), ConfigError);
}

// lidar::marginalRowsW over the tilt (lidar.tilt_information_fraction of OLIS: translation and
// yaw kept): the rows hold nothing about the tilt, and at every translation and yaw their information is share times the least
// the scan's information gives over all tilts.
TEST_CASE("translation and yaw rows give the information marginalised over the tilt", "[lidar][degeneracy]") {
  const std::vector<PlaneObs> obs = planeObservations(lt::boxRoom());
  // A pose with roll and pitch, so that the tilt axes (W's x and y) are not body axes.
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
  T_w_b.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.5, -0.7, 0.3).normalized()).toRotationMatrix();
  T_w_b.translation() = Eigen::Vector3d(-40.0, 7.0, 2.0);
  const Eigen::Matrix3d& R = T_w_b.linear();
  PoseInformation info;
  for (const PlaneObs& o : obs) info.addPlanePoint(R * o.n, R, o.p, 1.0 / (0.05 * 0.05));
  const Matrix6d& H = info.matrix();
  const double share = 0.75;
  const std::array<bool, 6> translation_yaw{true, true, true, false, false, true};
  const auto J = marginalRowsW(H, R, translation_yaw, share);
  REQUIRE(J.has_value());
  CHECK(J->rows() == 4);  // the box room holds all four
  const Matrix6d P = J->transpose() * *J;
  auto quad = [](const Matrix6d& M, const Vector6d& x) { return x.dot(M * x); };
  // x = [dp, R^T (a, b, c)]: (a, b) the tilt, c the yaw, all as rotations about W's axes.
  auto pose = [&](const Eigen::Vector3d& dp, const Eigen::Vector3d& rot_w) {
    Vector6d x;
    x << dp, R.transpose() * rot_w;
    return x;
  };
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d dp(g(rng), g(rng), g(rng));
    const double yaw = 0.05 * g(rng);
    // Nothing about the tilt: the prior is the same whatever (a, b).
    const Vector6d t = pose(Eigen::Vector3d::Zero(), Eigen::Vector3d(g(rng), g(rng), 0.0));
    CHECK(((*J) * t).norm() < 1e-9 * J->norm() * t.norm());
    // The least of H over the tilt, found by solving for it: H's quadratic form in (a, b) at
    // fixed dp and yaw is minimal where its gradient vanishes.
    Eigen::Matrix2d A;
    Eigen::Vector2d b;
    const Vector6d x0 = pose(dp, Eigen::Vector3d(0.0, 0.0, yaw));
    const Vector6d ea = pose(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
    const Vector6d eb = pose(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
    A << quad(H, ea), ea.dot(H * eb), ea.dot(H * eb), quad(H, eb);
    b << ea.dot(H * x0), eb.dot(H * x0);
    const Eigen::Vector2d ab = -A.ldlt().solve(b);
    const Vector6d x_min = x0 + ab(0) * ea + ab(1) * eb;
    // Relative to the quadratic forms: rounding of sums of ~10^3 rows.
    CHECK(std::fabs(quad(P, x0) - share * quad(H, x_min)) < 1e-9 * quad(H, x0));
    // And it is the least: any other tilt gives H more.
    const Vector6d x_other = x_min + 0.01 * g(rng) * ea + 0.01 * g(rng) * eb;
    CHECK(quad(H, x_other) >= quad(H, x_min) - 1e-9 * quad(H, x0));
    CHECK(quad(P, x0) <= share * quad(H, x0) * (1.0 + 1e-9));
  }
  // Nothing to give back: no information at all.
  CHECK_FALSE(marginalRowsW(Matrix6d::Zero(), R, translation_yaw, 0.5).has_value());
  CHECK_THROWS_AS(marginalRowsW(H, R, translation_yaw, 0.0), std::invalid_argument);
}

// lidar::marginalRowsW: the rows hold nothing about the marginalised coordinates of the W tangent
// [dp, R dtheta], and at every kept one their information is share times the least H gives over
// the marginalised ones. Two masks: the height alone, and the height with the tilt (what OLIS's
// lidar.vertical_information_fraction gives back: horizontal translation and yaw). A tunnel's
// rank-deficient H (nothing along its axis) gives rows that say nothing along the axis either.
TEST_CASE("marginal rows hold H's information over the kept W coordinates whatever the others", "[lidar][degeneracy]") {
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
  T_w_b.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(-0.2, 0.6, 0.8).normalized()).toRotationMatrix();
  const Eigen::Matrix3d& R = T_w_b.linear();
  auto quad = [](const Matrix6d& M, const Vector6d& x) { return x.dot(M * x); };
  // Unit tangent of coordinate i of x_w = [dp, R dtheta].
  auto wdir = [&](int i) {
    Vector6d x = Vector6d::Zero();
    if (i < 3) x(i) = 1.0;
    else x.tail<3>() = R.transpose().col(i - 3);
    return x;
  };
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  const std::array<bool, 6> height{true, true, false, true, true, true};
  const std::array<bool, 6> vertical{true, true, false, false, false, true};
  for (const auto& keep : {height, vertical}) {
    for (const bool tunnel : {false, true}) {
      const int kept = static_cast<int>(std::count(keep.begin(), keep.end(), true));
      INFO((tunnel ? "tunnel" : "box room") << ", " << kept << " coordinates kept");
      const std::vector<PlaneObs> obs = planeObservations(tunnel ? lt::tunnel(true) : lt::boxRoom());
      PoseInformation info;
      for (const PlaneObs& o : obs) info.addPlanePoint(R * o.n, R, o.p, 1.0 / (0.05 * 0.05));
      // The tunnel's H is small along its axis (body x, in W R e_x), not zero (the scene's far
      // end): projected out, so that H is rank-deficient there as a degenerate scan's prior is.
      const Vector6d axis = (Vector6d() << R.col(0), 0, 0, 0).finished();
      const Matrix6d Q = Matrix6d::Identity() - axis * axis.transpose();
      const Matrix6d H = tunnel ? Matrix6d(Q * info.matrix() * Q) : info.matrix();
      const double share = 0.4;
      const auto J = marginalRowsW(H, R, keep, share);
      REQUIRE(J.has_value());
      CHECK(J->cols() == 6);
      // In the tunnel one kept combination (the axis with the marginalised coordinates free) is blind.
      CHECK(J->rows() == (tunnel ? kept - 1 : kept));
      const Matrix6d P = J->transpose() * *J;
      Eigen::Matrix<double, 6, Eigen::Dynamic> E(6, 6 - kept);
      for (int i = 0, m = 0; i < 6; ++i)
        if (!keep[std::size_t(i)]) E.col(m++) = wdir(i);
      CHECK((*J * E).norm() < 1e-9 * J->norm());
      if (tunnel) CHECK(quad(P, axis) < 1e-9 * H.norm());
      for (int trial = 0; trial < 50; ++trial) {
        Vector6d x0 = Vector6d::Zero();
        for (int i = 0; i < 6; ++i)
          if (keep[std::size_t(i)]) x0 += (i < 3 ? 1.0 : 0.05) * g(rng) * wdir(i);
        // The least of H over the marginalised coordinates: where its gradient along them vanishes.
        const Eigen::VectorXd a = -(E.transpose() * H * E).ldlt().solve(E.transpose() * H * x0);
        const Vector6d x_min = x0 + E * a;
        // Relative to the quadratic forms: rounding of sums of ~10^3 rows.
        CHECK(std::fabs(quad(P, x0) - share * quad(H, x_min)) < 1e-9 * quad(H, x0) + 1e-12 * H.norm());
        // Whatever the marginalised coordinates, the same.
        Eigen::VectorXd other(6 - kept);
        for (int m = 0; m < other.size(); ++m) other(m) = g(rng);
        CHECK(std::fabs(quad(P, x0 + E * other) - quad(P, x0)) < 1e-9 * quad(H, x0) + 1e-9 * H.norm());
      }
    }
  }
  CHECK_FALSE(marginalRowsW(Matrix6d::Zero(), R, height, 0.5).has_value());
  CHECK_THROWS_AS(marginalRowsW(Matrix6d::Identity(), R, height, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(marginalRowsW(Matrix6d::Identity(), R, {true, true, true, true, true, true}, 0.5),
                  std::invalid_argument);
}

// lidar::marginalRows in other translation axes (OLIS's lidar.along_track_corridor_ratio:
// the track's [along, left, up]): the rows hold nothing along the marginalised axis, and at the
// kept coordinates share times the least H gives over it, x^T H x - (a^T H x)^2 / a^T H a for
// the unit tangent a along the axis. With W's own axes it is marginalRowsW.
TEST_CASE("marginal rows over the position along one axis keep the rest of H whatever that position",
          "[lidar][degeneracy]") {
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
  T_w_b.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.1, -0.3, 0.9).normalized()).toRotationMatrix();
  const Eigen::Matrix3d& R = T_w_b.linear();
  // The translation axes: the tunnel's axis (body x, in W R e_x) first, then two across it.
  Eigen::Matrix3d R_w_a;
  R_w_a.col(0) = R.col(0);
  R_w_a.col(1) = R.col(0).cross(Eigen::Vector3d::UnitZ()).normalized();
  R_w_a.col(2) = R_w_a.col(0).cross(R_w_a.col(1));
  const std::array<bool, 6> all_but_along{false, true, true, true, true, true};
  const Vector6d a = (Vector6d() << R_w_a.col(0), 0, 0, 0).finished();
  auto quad = [](const Matrix6d& M, const Vector6d& x) { return x.dot(M * x); };
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  for (const bool tunnel : {false, true}) {
    INFO((tunnel ? "tunnel" : "box room"));
    PoseInformation info;
    for (const PlaneObs& o : planeObservations(tunnel ? lt::tunnel(true) : lt::boxRoom()))
      info.addPlanePoint(R * o.n, R, o.p, 1.0 / (0.05 * 0.05));
    const Matrix6d& H = info.matrix();
    const double share = 0.7;
    const auto J = marginalRows(H, R_w_a, R, all_but_along, share);
    REQUIRE(J.has_value());
    CHECK(J->rows() == 5);
    const Matrix6d P = J->transpose() * *J;
    CHECK((*J * a).norm() < 1e-9 * J->norm());
    for (int trial = 0; trial < 50; ++trial) {
      Vector6d x;
      for (int i = 0; i < 6; ++i) x(i) = (i < 3 ? 1.0 : 0.05) * g(rng);
      const double least = quad(H, x) - std::pow(a.dot(H * x), 2) / quad(H, a);
      // Relative to the quadratic forms: rounding of sums of ~10^3 rows.
      CHECK(std::fabs(quad(P, x) - share * least) < 1e-9 * quad(H, x));
      CHECK(std::fabs(quad(P, x + g(rng) * a) - quad(P, x)) < 1e-9 * quad(H, x));
    }
    // W's axes: the same rows as marginalRowsW.
    const std::array<bool, 6> height{true, true, false, true, true, true};
    const auto Jw = marginalRowsW(H, R, height, share);
    const auto Ji = marginalRows(H, Eigen::Matrix3d::Identity(), R, height, share);
    REQUIRE(Jw.has_value());
    REQUIRE(Ji.has_value());
    CHECK((*Jw - *Ji).norm() == 0.0);
  }
  Eigen::Matrix3d skewed = R_w_a;
  skewed.col(1) *= 1.01;
  CHECK_THROWS_AS(marginalRows(Matrix6d::Identity(), skewed, R, all_but_along, 0.5), std::invalid_argument);
  CHECK_THROWS_AS(marginalRows(Matrix6d::Identity(), R_w_a, R, all_but_along, 0.0), std::invalid_argument);
}

namespace {
// The plane rows of a synthetic scene's features, seen from its origin.
PoseInformation planeInformation(const lt::Scene& scene) {
  PoseInformation info;
  for (const PlaneObs& o : planeObservations(scene)) info.addPlanePoint(o.n, Eigen::Matrix3d::Identity(), o.p);
  return info;
}
}  // namespace

// lidar::translationInformationShare: a tunnel's plane normals face its axis hardly at all, a box
// room's face each of its three axes about equally; the shares of three orthogonal axes add up to
// 1 (the trace).
TEST_CASE("the translation information share along an axis is what the normals face", "[lidar][degeneracy]") {
  const PoseInformation tunnel = planeInformation(lt::tunnel(true)), room = planeInformation(lt::boxRoom());
  const double along = translationInformationShare(tunnel.matrix(), Eigen::Vector3d::UnitX());
  INFO("tunnel along its axis " << along);
  // Only the far end of the synthetic tunnel faces its axis: a few percent of the features at most.
  CHECK(along < 0.05);
  double sum = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double s = translationInformationShare(room.matrix(), 3.0 * Eigen::Vector3d::Unit(i));  // normalised
    INFO("box room axis " << i << ": " << s);
    CHECK(s > 0.15);
    CHECK(s < 0.6);
    sum += s;
  }
  CHECK(sum == Approx(1.0).epsilon(1e-12));
  CHECK(translationInformationShare(Matrix6d::Zero(), Eigen::Vector3d::UnitX()) == 0.0);
  CHECK_THROWS_AS(translationInformationShare(tunnel.matrix(), Eigen::Vector3d::Zero()), std::invalid_argument);
  CHECK_THROWS_AS(translationInformationShare(tunnel.matrix(), Eigen::Vector3d(NAN, 0.0, 0.0)),
                  std::invalid_argument);
}


// lidar::isCorridor: the along-track share against the horizontal share across, whatever the
// forward axis's tilt and length.
TEST_CASE("a tunnel is a corridor along its axis, a box room along none of its axes", "[lidar][degeneracy]") {
  const PoseInformation tunnel = planeInformation(lt::tunnel(true)), room = planeInformation(lt::boxRoom());
  const double along = translationInformationShare(tunnel.matrix(), Eigen::Vector3d::UnitX());
  const double across = translationInformationShare(tunnel.matrix(), Eigen::Vector3d::UnitY());
  INFO("tunnel: along " << along << ", across " << across);
  // The test's own threshold, just above and below the tunnel's ratio.
  const double ratio = along / across;
  CHECK(isCorridor(tunnel.matrix(), Eigen::Vector3d::UnitX(), 1.01 * ratio));
  CHECK_FALSE(isCorridor(tunnel.matrix(), Eigen::Vector3d::UnitX(), 0.99 * ratio));
  // The shipped 0.1 (config/olis.yaml): along its axis, pitched 5 deg, either way, any length.
  CHECK(isCorridor(tunnel.matrix(), Eigen::Vector3d::UnitX(), 0.1));
  CHECK(isCorridor(tunnel.matrix(), -3.0 * Eigen::Vector3d(std::cos(0.087), 0.0, std::sin(0.087)), 0.1));
  // Across the tunnel: its axis is the "across" then.
  CHECK_FALSE(isCorridor(tunnel.matrix(), Eigen::Vector3d::UnitY(), 0.1));
  for (const Eigen::Vector3d& f : {Eigen::Vector3d::UnitX().eval(), Eigen::Vector3d::UnitY().eval(),
                                   Eigen::Vector3d(1.0, 1.0, 0.0)})
    CHECK_FALSE(isCorridor(room.matrix(), f, 0.1));
  // Off at ratio 0, and no horizontal direction to judge.
  CHECK_FALSE(isCorridor(tunnel.matrix(), Eigen::Vector3d::UnitX(), 0.0));
  CHECK_FALSE(isCorridor(tunnel.matrix(), Eigen::Vector3d::UnitZ(), 0.1));
  CHECK_FALSE(isCorridor(tunnel.matrix(), Eigen::Vector3d(NAN, 0.0, 0.0), 0.1));
  // The track frame it judges on: along = the horizontal part of the axis, left of it, up.
  const auto R = raillomer::lidar::horizontalTrackFrame(Eigen::Vector3d(3.0, 4.0, 1.0));
  REQUIRE(R);
  CHECK((R->col(0) - Eigen::Vector3d(0.6, 0.8, 0.0)).norm() < 1e-15);
  CHECK((R->col(1) - Eigen::Vector3d(-0.8, 0.6, 0.0)).norm() < 1e-15);
  CHECK(R->col(2) == Eigen::Vector3d::UnitZ());
  CHECK(std::abs(R->determinant() - 1.0) < 1e-15);
  CHECK_FALSE(raillomer::lidar::horizontalTrackFrame(Eigen::Vector3d::UnitZ()));
  CHECK_FALSE(raillomer::lidar::horizontalTrackFrame(Eigen::Vector3d(NAN, 0.0, 0.0)));
}
