// Line and plane fits of map neighbours (accept real lines/planes, reject blobs, scattered and
// far neighbours), correspondence search against a LocalMap and the factors built from it.
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>

#include "raillomer/factors/lidar_edge.h"
#include "raillomer/factors/lidar_plane.h"
#include "raillomer/graph/errors.h"
#include "raillomer/graph/thread_pool.h"
#include "raillomer/graph/values.h"
#include "raillomer/lidar/correspondence.h"
#include "raillomer_catch.h"

using namespace raillomer::lidar;

namespace {

// Neighbours from points, with squared distances to the query.
std::vector<MapNeighbor> neighbours(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& q) {
  std::vector<MapNeighbor> nb;
  for (const auto& p : pts) nb.push_back({p, (p - q).squaredNorm()});
  return nb;
}

// 2 cm range noise of a typical spinning LiDAR, 1 sigma per axis (the noise the thresholds
// are designed for).
constexpr double kNoiseM = 0.02;

std::vector<Eigen::Vector3d> onLine(std::mt19937& rng, const Eigen::Vector3d& c, const Eigen::Vector3d& dir, int n,
                                    double spacing_m) {
  std::normal_distribution<double> g(0.0, kNoiseM);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i) {
    const double s = (i - (n - 1) / 2.0) * spacing_m;
    pts.push_back(c + s * dir.normalized() + Eigen::Vector3d(g(rng), g(rng), g(rng)));
  }
  return pts;
}

std::vector<Eigen::Vector3d> onPlane(std::mt19937& rng, const Eigen::Vector3d& c, const Eigen::Vector3d& n_w,
                                     int count, double half_size_m) {
  std::uniform_real_distribution<double> u(-half_size_m, half_size_m);
  std::normal_distribution<double> g(0.0, kNoiseM);
  const Eigen::Vector3d a = n_w.unitOrthogonal();
  const Eigen::Vector3d b = n_w.normalized().cross(a);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < count; ++i) pts.push_back(c + u(rng) * a + u(rng) * b + g(rng) * n_w.normalized());
  return pts;
}

std::vector<Eigen::Vector3d> blob(std::mt19937& rng, const Eigen::Vector3d& c, int count, double sigma_m) {
  std::normal_distribution<double> g(0.0, sigma_m);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < count; ++i) pts.push_back(c + Eigen::Vector3d(g(rng), g(rng), g(rng)));
  return pts;
}

double angleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) * 180.0 / M_PI;
}

}  // namespace

TEST_CASE("fitLine accepts noisy lines and rejects planes, blobs, bent and far neighbours", "[lidar]") {
  const CorrespondenceConfig cfg;
  std::mt19937 rng(3);
  const Eigen::Vector3d q(1.0, 2.0, 0.5);
  // 100 random lines: 5 points 0.2 m apart (a pole or building corner seen by 5 scan lines).
  int accepted = 0;
  double sum_sq_angle_deg2 = 0.0;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::Vector3d dir(u(rng), u(rng), u(rng));
    const auto nb = neighbours(onLine(rng, q, dir, 5, 0.2), q);
    const LineFit fit = fitLine(nb.data(), 5, cfg);
    if (fit.status == FitStatus::Ok) ++accepted;
    sum_sq_angle_deg2 += std::pow(angleDeg(fit.direction_w, dir), 2);
    REQUIRE(fit.eigenvalues_m2(0) >= fit.eigenvalues_m2(1));
  }
  // Every noisy line is accepted: along-line variance 0.08 m^2 (0.2 m spacing) vs 2 cm noise
  // (4e-4 m^2), a ratio near 200 against the threshold of 3.
  REQUIRE(accepted == 100);
  // Direction error per transverse axis: sigma / sqrt(sum s_i^2) = 0.02 / sqrt(0.4) rad = 1.8
  // deg, so the RMS angle is sqrt(2) x 1.8 = 2.6 deg. The RMS of 100 samples is within +-7 %
  // (1 sigma); 1.6 x the expectation (4.1 deg) is > 8 sigma of the RMS yet fails a fit that is
  // wrong by more than a factor of 1.6.
  const double rms_angle_deg = std::sqrt(sum_sq_angle_deg2 / 100.0);
  INFO("RMS line direction error " << rms_angle_deg << " deg");
  REQUIRE(rms_angle_deg < 1.6 * std::sqrt(2.0) * (0.02 / std::sqrt(0.4)) * 180.0 / M_PI);

  // Blobs (vegetation-like scatter, 0.1 and 0.3 m) and planar patches are not lines. Five
  // random points can fall nearly on a line by chance, so acceptance is counted: the 3x
  // eigenvalue ratio plus the 0.2 m point-to-line test must refuse nearly all.
  int blob_as_line = 0, plane_as_line = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const auto b1 = neighbours(blob(rng, q, 5, 0.1), q);
    const auto b3 = neighbours(blob(rng, q, 5, 0.3), q);
    const auto plane = neighbours(onPlane(rng, q, Eigen::Vector3d(0.2, 0.1, 1.0), 5, 0.4), q);
    if (fitLine(b1.data(), 5, cfg).status == FitStatus::Ok) ++blob_as_line;
    if (fitLine(b3.data(), 5, cfg).status == FitStatus::Ok) ++blob_as_line;
    if (fitLine(plane.data(), 5, cfg).status == FitStatus::Ok) ++plane_as_line;
  }
  INFO("blobs taken for lines: " << blob_as_line << " / 400, planar patches: " << plane_as_line << " / 200");
  // Expected (4000 draws off-line): blobs 0.1 m 8 %, 0.3 m 0.1 % -> 16 of 400 (sd 3.9);
  // patches 4 % -> 8 of 200 (sd 2.7). Bounds 30 and 16 leave > 2.9 sd of margin; the ratio test
  // alone (LOAM) would give ~100 and ~86 and fail them.
  REQUIRE(blob_as_line <= 30);
  REQUIRE(plane_as_line <= 16);

  std::vector<Eigen::Vector3d> bent = onLine(rng, q, Eigen::Vector3d::UnitX(), 4, 0.25);
  bent.push_back(q + Eigen::Vector3d(0.0, 0.35, 0.0));  // 0.35 m off the line
  const auto bn = neighbours(bent, q);
  const LineFit bentf = fitLine(bn.data(), 5, cfg);
  // Refused by the RMS-thickness test (0.35 / sqrt(5) = 0.16 m > 0.05 m) before the 0.2 m
  // point test is reached: with 5 points, RMS <= 0.05 m implies every point within 0.11 m.
  REQUIRE(bentf.status == FitStatus::TooThick);

  auto far = neighbours(onLine(rng, q + Eigen::Vector3d(0, 0, 1.5), Eigen::Vector3d::UnitX(), 5, 0.2), q);
  REQUIRE(fitLine(far.data(), 5, cfg).status == FitStatus::TooFar);
  REQUIRE(fitLine(far.data(), 3, cfg).status == FitStatus::TooFewPoints);
}

TEST_CASE("fitPlane accepts noisy planes and rejects blobs, collinear and off-plane neighbours", "[lidar]") {
  const CorrespondenceConfig cfg;
  std::mt19937 rng(5);
  const Eigen::Vector3d q(-3.0, 1.0, 0.2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int accepted = 0;
  double sum_sq_offset_m2 = 0.0;
  std::vector<double> angles_deg;
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::Vector3d n(u(rng), u(rng), u(rng));
    const auto pts = onPlane(rng, q, n, 5, 0.4);
    const auto nb = neighbours(pts, q);
    const PlaneFit fit = fitPlane(nb.data(), 5, cfg);
    if (fit.status == FitStatus::Ok) ++accepted;
    angles_deg.push_back(angleDeg(fit.normal_w, n));
    // The true plane passes through q: |n.q + d| is the fitted plane's offset error at q.
    sum_sq_offset_m2 += std::pow(fit.normal_w.dot(q) + fit.offset_w, 2);
    REQUIRE(std::abs(fit.normal_w.norm() - 1.0) < 1e-12);
  }
  // Five points of an 0.8 m patch spread ~0.05 m^2 per in-plane axis against 4e-4 m^2 of
  // noise. Rarely 5 random points fall nearly on a line (then the normal is undefined and the
  // fit is rightly refused): allow 5 of 100.
  std::nth_element(angles_deg.begin(), angles_deg.begin() + 50, angles_deg.end());
  const double median_angle_deg = angles_deg[50];
  const double rms_offset_m = std::sqrt(sum_sq_offset_m2 / 100.0);
  INFO("accepted planes " << accepted << " / 100, median normal error " << median_angle_deg << " deg, RMS offset "
                          << rms_offset_m << " m");
  REQUIRE(accepted >= 95);
  // Normal tilt per in-plane axis ~ sigma / sqrt(sum (x_i - mean)^2) = 0.02 / sqrt(4 x 0.053)
  // = 0.043 rad = 2.5 deg; the angle is Rayleigh-like with median 1.18 x 2.5 = 2.9 deg (more
  // for random patches that are nearly collinear: a heavy tail, hence the median, not the RMS
  // or the maximum). Bound 1.5 x the expectation (4.4 deg; the median of 100 varies ~10 %).
  // Offset at q: noise / sqrt(5) = 9 mm plus tilt x distance of q from the centroid
  // (~0.25 m: 10 mm): RMS ~ 14 mm, bound 2 x = 28 mm.
  REQUIRE(median_angle_deg < 1.5 * 1.18 * 0.043 * 180.0 / M_PI);
  REQUIRE(rms_offset_m < 0.028);

  // Blobs of 0.5 m spread (vegetation within the 1 m neighbourhood): 5 points of a blob can
  // be nearly coplanar by chance, so acceptance is counted. Measured off-line with 2000 draws:
  // A-LOAM's tests (ratio + 0.2 m) accept 10 %, with the 5 cm RMS-thickness test 2.5 %. Bound:
  // 8 / 200 (4 %; binomial mean 5, sd 2.2, so > 1.3 sd of margin) -- without the thickness test
  // the expected 20 would fail it.
  int blob_ok = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const auto b = neighbours(blob(rng, q, 5, 0.5), q);
    if (fitPlane(b.data(), 5, cfg).status == FitStatus::Ok) ++blob_ok;
  }
  INFO("0.5 m blobs taken for planes: " << blob_ok << " / 200");
  REQUIRE(blob_ok <= 8);

  // Collinear points (one scan line on the ground): normal undefined.
  const auto line = neighbours(onLine(rng, q, Eigen::Vector3d(1, 1, 0), 5, 0.2), q);
  REQUIRE(fitPlane(line.data(), 5, cfg).status == FitStatus::NotPlanar);
  // Four points on a plane and one 0.4 m off it.
  auto pts = onPlane(rng, q, Eigen::Vector3d::UnitZ(), 4, 0.4);
  pts.push_back(q + Eigen::Vector3d(0.1, 0.1, 0.4));
  const auto off = neighbours(pts, q);
  REQUIRE(fitPlane(off.data(), 5, cfg).status == FitStatus::TooThick);  // RMS 0.4/sqrt(5) > 0.05 m
  // With more neighbours one far point can hide in the RMS; then the 0.2 m point test acts.
  // 39 points on the plane and one 0.25 m off: RMS ~ sqrt(0.25^2/40 + 0.02^2) = 0.045 m passes,
  // the point test (0.24 m > 0.2 m) refuses.
  CorrespondenceConfig k40 = cfg;
  k40.num_neighbors = 40;
  auto pts40 = onPlane(rng, q, Eigen::Vector3d::UnitZ(), 39, 0.4);
  pts40.push_back(q + Eigen::Vector3d(0.1, 0.1, 0.25));
  const auto off40 = neighbours(pts40, q);
  const PlaneFit f40 = fitPlane(off40.data(), 40, k40);
  INFO("40-point fit: max distance " << f40.max_point_distance_m << " m");
  REQUIRE(f40.status == FitStatus::PointOffModel);
}

TEST_CASE("findCorrespondences matches scan features to the map and the factors measure the distances", "[lidar]") {
  std::mt19937 rng(9);
  // Map: a vertical pole at (5, 2) and the ground z = -1.5 (the points are in W).
  std::vector<Eigen::Vector3d> pole, ground;
  for (int i = 0; i < 30; ++i) pole.push_back(Eigen::Vector3d(5.0, 2.0, -1.5 + 0.1 * i));
  for (int ix = -20; ix <= 20; ++ix)
    for (int iy = -20; iy <= 20; ++iy) ground.push_back(Eigen::Vector3d(0.3 * ix, 0.3 * iy, -1.5));
  LocalMap map;
  map.insertKeyframe(0, pole, ground);

  // The scan sees the pole and the ground from T_w_l (B = L); its points are offset from the
  // surfaces by known amounts so that the factor residuals can be checked.
  Eigen::Isometry3d T_w_l = Eigen::Isometry3d::Identity();
  T_w_l.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_w_l.translation() = Eigen::Vector3d(0.5, -0.2, 0.1);
  const Eigen::Isometry3d T_l_w = T_w_l.inverse();
  const std::vector<Eigen::Vector3d> edges_l = {T_l_w * Eigen::Vector3d(5.1, 2.0, -0.5),   // 0.1 m off the pole
                                                T_l_w * Eigen::Vector3d(-4.0, -4.0, 3.0)};  // nothing there
  const std::vector<Eigen::Vector3d> planes_l = {T_l_w * Eigen::Vector3d(1.0, 1.0, -1.45),  // 5 cm above
                                                 T_l_w * Eigen::Vector3d(0.0, 0.0, 4.0)};   // far above
  const CorrespondenceConfig cfg;
  const Correspondences c = findCorrespondences(map, edges_l, planes_l, T_w_l, Eigen::Isometry3d::Identity(), cfg);
  INFO(c.stats.summary());
  REQUIRE(c.stats.edge_queries == 2);
  REQUIRE(c.stats.plane_queries == 2);
  REQUIRE(c.edges.size() == 1);
  REQUIRE(c.planes.size() == 1);
  REQUIRE(c.stats.edge_rejected[static_cast<int>(FitStatus::TooFar)] == 1);
  REQUIRE(c.stats.plane_rejected[static_cast<int>(FitStatus::TooFar)] == 1);
  REQUIRE(angleDeg(c.edges[0].e2_w - c.edges[0].e1_w, Eigen::Vector3d::UnitZ()) < 1e-6);
  REQUIRE(angleDeg(c.planes[0].n_w, Eigen::Vector3d::UnitZ()) < 1e-6);

  // The factors at the true pose: the residual norms are the offsets (exact geometry, so to
  // rounding: 1e-9 m).
  const auto factors = makeLidarFactors(c, raillomer::X(0), Eigen::Isometry3d::Identity(), cfg);
  REQUIRE(factors.size() == 2);
  REQUIRE(factors[0]->name() == "lidar_edge");
  REQUIRE(factors[1]->name() == "lidar_plane");
  raillomer::Values values;
  values.insertPose(raillomer::X(0), T_w_l);
  const double* params[1] = {values.data(raillomer::X(0))};
  double r[2];
  REQUIRE(factors[0]->evaluate(params, r, nullptr));
  REQUIRE(std::hypot(r[0], r[1]) == Approx(0.1).margin(1e-9));
  REQUIRE(factors[1]->evaluate(params, r, nullptr));
  REQUIRE(std::abs(r[0]) == Approx(0.05).margin(1e-9));
  REQUIRE(factors[0]->robust() != nullptr);
  REQUIRE(factors[0]->robust()->scale() == Approx(cfg.robust_scale_m / cfg.edge_sigma_m));
}

TEST_CASE("makeLidarFactors with a variance weight tensor scales each factor's sigma by its direction", "[lidar]") {
  // An edge along W's z and a plane with normal W's x; W = diag(4, 9, 16) in W.
  Correspondences c;
  EdgeCorrespondence e;
  e.p_l = Eigen::Vector3d(1.0, 0.0, 0.0);
  e.e1_w = Eigen::Vector3d(0.0, 0.0, 0.0);
  e.e2_w = Eigen::Vector3d(0.0, 0.0, 1.0);
  c.edges.push_back(e);
  PlaneCorrespondence p;
  p.p_l = Eigen::Vector3d(2.0, 1.0, 0.0);
  p.n_w = Eigen::Vector3d::UnitX();
  p.d_w = -1.0;
  c.planes.push_back(p);
  const CorrespondenceConfig cfg;
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const Eigen::Matrix3d W = Eigen::Vector3d(4.0, 9.0, 16.0).asDiagonal();
  raillomer::Values values;
  values.insertPose(raillomer::X(0), I);
  const double* params[1] = {values.data(raillomer::X(0))};
  // The whitened residual is the plain one over sigma; the plain residuals do not change.
  auto whitened = [&](const std::vector<std::shared_ptr<raillomer::Factor>>& f, int i) {
    const raillomer::Factor& factor = *f[static_cast<size_t>(i)];
    double r[2] = {0.0, 0.0};
    REQUIRE(factor.evaluate(params, r, nullptr));
    factor.noise()->whitenResidual(r);
    return factor.residualDim() == 1 ? std::abs(r[0]) : std::hypot(r[0], r[1]);
  };
  const auto plain = makeLidarFactors(c, raillomer::X(0), I, cfg);
  const auto same = makeLidarFactors(c, raillomer::X(0), I, cfg, Eigen::Matrix3d::Identity());
  const auto weighted = makeLidarFactors(c, raillomer::X(0), I, cfg, W);
  REQUIRE(weighted.size() == 2);
  // Plain residuals: the edge point is 1 m from the z axis, the plane point 1 m off x = 1.
  REQUIRE(whitened(plain, 0) == Approx(1.0 / cfg.edge_sigma_m).epsilon(1e-12));
  REQUIRE(whitened(plain, 1) == Approx(1.0 / cfg.plane_sigma_m).epsilon(1e-12));
  REQUIRE(whitened(same, 0) == Approx(whitened(plain, 0)).epsilon(1e-12));
  REQUIRE(whitened(same, 1) == Approx(whitened(plain, 1)).epsilon(1e-12));
  // The edge along z measures x and y: w = (4 + 9) / 2. The plane along x: w = 4.
  REQUIRE(whitened(weighted, 0) == Approx(whitened(plain, 0) / std::sqrt(6.5)).epsilon(1e-12));
  REQUIRE(whitened(weighted, 1) == Approx(whitened(plain, 1) / 2.0).epsilon(1e-12));
  // The robust kernel keeps its scale in metres.
  REQUIRE(weighted[1]->robust()->scale() == Approx(cfg.robust_scale_m / (2.0 * cfg.plane_sigma_m)));
  // A rotated tensor weighs by the normal's direction: W = R diag(4, 9, 16) R^T with R a
  // quarter turn about z puts 9 along W's x.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.5 * M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto turned = makeLidarFactors(c, raillomer::X(0), I, cfg, R * W * R.transpose());
  REQUIRE(whitened(turned, 1) == Approx(whitened(plain, 1) / 3.0).epsilon(1e-12));
  REQUIRE(whitened(turned, 0) == Approx(whitened(plain, 0) / std::sqrt(6.5)).epsilon(1e-12));
  // Bad tensors are refused, not used.
  Eigen::Matrix3d bad = W;
  bad(0, 0) = std::nan("");
  REQUIRE_THROWS_WITH(makeLidarFactors(c, raillomer::X(0), I, cfg, bad), Catch::Contains("not finite"));
  bad = W;
  bad(0, 0) = -1.0;
  REQUIRE_THROWS_WITH(makeLidarFactors(c, raillomer::X(0), I, cfg, bad), Catch::Contains("weight <= 0"));
}

TEST_CASE("CorrespondenceConfig validation names the bad field", "[lidar]") {
  CorrespondenceConfig cfg;
  cfg.num_neighbors = 2;
  REQUIRE_THROWS_WITH(validate(cfg), Catch::Contains("num_neighbors"));
  cfg = CorrespondenceConfig();
  cfg.edge_min_eigen_ratio = 1.0;
  REQUIRE_THROWS_AS(validate(cfg), raillomer::ConfigError);
  cfg = CorrespondenceConfig();
  cfg.robust_kernel = "welsch";
  REQUIRE_THROWS_WITH(validate(cfg), Catch::Contains("robust_kernel"));
  REQUIRE_NOTHROW(validate(CorrespondenceConfig()));
}

namespace {

// Exact equality of two correspondence sets (same order, same numbers).
bool sameCorrespondences(const Correspondences& a, const Correspondences& b) {
  if (a.edges.size() != b.edges.size() || a.planes.size() != b.planes.size()) return false;
  for (std::size_t i = 0; i < a.edges.size(); ++i) {
    if (a.edges[i].p_l != b.edges[i].p_l || a.edges[i].e1_w != b.edges[i].e1_w || a.edges[i].e2_w != b.edges[i].e2_w)
      return false;
  }
  for (std::size_t i = 0; i < a.planes.size(); ++i) {
    if (a.planes[i].p_l != b.planes[i].p_l || a.planes[i].n_w != b.planes[i].n_w || a.planes[i].d_w != b.planes[i].d_w)
      return false;
  }
  for (int s = 0; s < kNumFitStatus; ++s) {
    if (a.stats.edge_rejected[s] != b.stats.edge_rejected[s] || a.stats.plane_rejected[s] != b.stats.plane_rejected[s])
      return false;
  }
  return a.stats.edge_queries == b.stats.edge_queries && a.stats.plane_queries == b.stats.plane_queries &&
         a.stats.edge_accepted == b.stats.edge_accepted && a.stats.plane_accepted == b.stats.plane_accepted &&
         a.stats.plane_grazing == b.stats.plane_grazing;
}

}  // namespace

TEST_CASE("the search keeps a query's neighbour scatter only while its neighbours are the same points", "[lidar]") {
  LocalMap map;
  map.insertKeyframe(0, {}, {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0)});
  CorrespondenceSearch search;
  search.bind(map, 0, 2, 5);
  MapNeighbor nb[5];
  const Eigen::Vector3d pts[5] = {{0, 0, 0}, {1, 0, 0.1}, {0, 1, 0}, {1, 1, 0.2}, {0.5, 0.3, -0.1}};
  for (int i = 0; i < 5; ++i) nb[i].p_w = pts[i];
  // The reference: the centroid and covariance eigen-decomposition of the five points.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p / 5.0;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) C += (p - mean) * (p - mean).transpose() / 5.0;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  const CorrespondenceSearch::Scatter first = search.scatter(FeatureKind::Plane, 1, nb, 5);
  CHECK(search.stats().scatters_reused == 0);
  CHECK((first.centroid - mean).norm() < 1e-12);
  CHECK((first.eigenvalues - es.eigenvalues()).norm() < 1e-12);
  CHECK(std::abs(first.eigenvectors.col(0).dot(es.eigenvectors().col(0))) == Approx(1.0).margin(1e-9));
  // The same points again: kept, bit for bit.
  const CorrespondenceSearch::Scatter again = search.scatter(FeatureKind::Plane, 1, nb, 5);
  CHECK(search.stats().scatters_reused == 1);
  CHECK(again.centroid == first.centroid);
  CHECK(again.eigenvectors == first.eigenvectors);
  // Another query index, another kind's slot, fewer points or one point moved: computed anew.
  search.scatter(FeatureKind::Plane, 0, nb, 5);
  search.scatter(FeatureKind::Plane, 1, nb, 4);
  CHECK(search.stats().scatters_reused == 1);
  nb[3].p_w.z() += 1e-9;
  const CorrespondenceSearch::Scatter moved = search.scatter(FeatureKind::Plane, 1, nb, 5);
  CHECK(search.stats().scatters_reused == 1);
  CHECK(moved.centroid.z() != first.centroid.z());
  // Outside what bind() sized: an error, not a write out of bounds.
  CHECK_THROWS_AS(search.scatter(FeatureKind::Plane, 2, nb, 5), std::invalid_argument);
  CHECK_THROWS_AS(search.scatter(FeatureKind::Edge, 0, nb, 5), std::invalid_argument);
  // A changed map forgets the kept scatters.
  nb[3].p_w.z() -= 1e-9;
  search.scatter(FeatureKind::Plane, 1, nb, 5);
  map.insertKeyframe(1, {}, {Eigen::Vector3d(5, 5, 5)});
  search.bind(map, 0, 2, 5);
  const int before = search.stats().scatters_reused;
  search.scatter(FeatureKind::Plane, 1, nb, 5);
  CHECK(search.stats().scatters_reused == before);
}

TEST_CASE("the neighbour cache gives the same correspondences as fresh searches and reuses them for small moves",
          "[lidar]") {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 0.02);
  // A map of scattered planar patches and poles (random, so that neighbour gaps vary), and
  // scan features near it.
  std::vector<Eigen::Vector3d> map_edges, map_planes, scan_edges, scan_planes;
  for (int i = 0; i < 3000; ++i) map_planes.push_back(Eigen::Vector3d(10 * u(rng), 10 * u(rng), g(rng)));
  for (int i = 0; i < 400; ++i)
    map_edges.push_back(Eigen::Vector3d(std::round(5 * u(rng)) * 4, 3.0, 2 + 2 * u(rng)) +
                        Eigen::Vector3d(g(rng), g(rng), g(rng)));
  for (int i = 0; i < 500; ++i) scan_planes.push_back(Eigen::Vector3d(8 * u(rng), 8 * u(rng), g(rng)));
  for (int i = 0; i < 100; ++i) scan_edges.push_back(map_edges[static_cast<std::size_t>(i)] + Eigen::Vector3d(g(rng), 0.05, g(rng)));
  LocalMap map;
  map.insertKeyframe(0, map_edges, map_planes);
  const CorrespondenceConfig cfg;
  CorrespondenceSearch search;
  // A registration-like sequence of poses: moves of 1 m, 10 cm, 1 cm, 1 mm, 0.1 mm and back.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  int reused_small_moves = 0, scatters_reused_small_moves = 0;
  for (double step_m : {0.0, 1.0, 0.1, 0.01, 0.001, 0.0001, -1.111}) {
    T.translation() += Eigen::Vector3d(step_m, 0.5 * step_m, 0.1 * step_m);
    T.linear() = Eigen::AngleAxisd(0.01 * step_m, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T.linear();
    const int reused_before = search.stats().reused;
    const int scatters_before = search.stats().scatters_reused;
    const Correspondences cached = findCorrespondences(map, scan_edges, scan_planes, T, Eigen::Isometry3d::Identity(),
                                                       cfg, &search);
    const Correspondences fresh = findCorrespondences(map, scan_edges, scan_planes, T, Eigen::Isometry3d::Identity(), cfg);
    INFO("step " << step_m << " m: " << fresh.stats.summary());
    REQUIRE(fresh.planes.size() > 100);  // the comparison is not between empty sets
    REQUIRE(sameCorrespondences(cached, fresh));
    if (std::abs(step_m) > 0.0 && std::abs(step_m) <= 0.01) {
      reused_small_moves += search.stats().reused - reused_before;
      scatters_reused_small_moves += search.stats().scatters_reused - scatters_before;
    }
  }
  // Moves of <= 1 cm against map spacings of ~0.2 m: most of the 3 x 600 queries are reused,
  // and most of their neighbour sets are the same points, whose scatter is kept (the
  // correspondences above are equal to the fresh ones all the same).
  CHECK(reused_small_moves > 900);
  CHECK(scatters_reused_small_moves > 500);
  // A changed map invalidates the cache: every query searches again, and the answers follow the
  // new map.
  map.insertKeyframe(1, map_edges, std::vector<Eigen::Vector3d>(map_planes.begin(), map_planes.begin() + 1000));
  const int searches_before = search.stats().searches;
  const Correspondences cached = findCorrespondences(map, scan_edges, scan_planes, T, Eigen::Isometry3d::Identity(),
                                                     cfg, &search);
  CHECK(search.stats().searches - searches_before == static_cast<int>(scan_edges.size() + scan_planes.size()));
  REQUIRE(sameCorrespondences(
      cached, findCorrespondences(map, scan_edges, scan_planes, T, Eigen::Isometry3d::Identity(), cfg)));

  // On a thread pool, with and without a cache: the same correspondences, counts and cache
  // statistics, in the same order. With the sensor 1.5 m over the patches and an 8 deg cut,
  // the farther planes (beyond ~10.7 m) are refused as grazing, so that count is compared too.
  CorrespondenceConfig cut = cfg;
  cut.plane_min_incidence_deg = 8.0;
  const Eigen::Vector3d up(0.0, 0.0, 1.5);
  std::vector<Eigen::Vector3d> edges_up = scan_edges, planes_up = scan_planes;  // in a sensor frame 1.5 m up
  for (Eigen::Vector3d& p : edges_up) p -= up;
  for (Eigen::Vector3d& p : planes_up) p -= up;
  for (int threads : {2, 3}) {
    raillomer::ThreadPool pool(threads);
    CorrespondenceSearch serial_search, pooled_search;
    Eigen::Isometry3d Tp = Eigen::Isometry3d::Identity();
    Tp.translation() = up;
    int grazing = 0;
    for (double step_m : {0.0, 0.01, 0.001, 0.3}) {
      Tp.translation() += Eigen::Vector3d(step_m, -step_m, 0.0);
      const Correspondences serial =
          findCorrespondences(map, edges_up, planes_up, Tp, Eigen::Isometry3d::Identity(), cut, &serial_search);
      const Correspondences pooled = findCorrespondences(map, edges_up, planes_up, Tp, Eigen::Isometry3d::Identity(),
                                                         cut, &pooled_search, &pool);
      const Correspondences pooled_fresh = findCorrespondences(map, edges_up, planes_up, Tp,
                                                               Eigen::Isometry3d::Identity(), cut, nullptr, &pool);
      INFO("threads " << threads << ", step " << step_m << " m: " << serial.stats.summary());
      REQUIRE(serial.planes.size() > 100);
      CHECK(sameCorrespondences(serial, pooled));
      CHECK(sameCorrespondences(serial, pooled_fresh));
      CHECK(pooled_search.stats().searches == serial_search.stats().searches);
      CHECK(pooled_search.stats().reused == serial_search.stats().reused);
      CHECK(pooled_search.stats().scatters_reused == serial_search.stats().scatters_reused);
      grazing += serial.stats.plane_grazing;
    }
    CHECK(grazing > 0);
    CHECK(serial_search.stats().reused > 0);
  }
}

TEST_CASE("verticalPlanesOfLines keeps a point's height over its line and drops the sideways offset", "[lidar]") {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  // A level rail along x at z = -1.6, a rail on a 10 per mille grade along y, and a vertical pole.
  const double g = 0.01;
  std::vector<EdgeCorrespondence> lines = {
      {Eigen::Vector3d(3, 0.2, -1.5), Eigen::Vector3d(0, 0.75, -1.6), Eigen::Vector3d(1, 0.75, -1.6)},
      {Eigen::Vector3d(0, 4, 0), Eigen::Vector3d(2, 0, -1.6), Eigen::Vector3d(2, 1, -1.6 + g)},
      {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(5, 5, 0), Eigen::Vector3d(5, 5, 1)},
  };
  int dropped = -1;
  const std::vector<PlaneCorrespondence> planes = verticalPlanesOfLines(lines, up, &dropped);
  REQUIRE(dropped == 1);  // the pole: no vertical plane through a vertical line
  REQUIRE(planes.size() == 2);
  auto residual = [](const PlaneCorrespondence& pc, const Eigen::Vector3d& p_w) { return pc.n_w.dot(p_w) + pc.d_w; };
  // Level rail: the normal is up, the residual the height over the rail (0.1 m), whatever the
  // sideways offset (0.55 m here).
  REQUIRE((planes[0].n_w - up).norm() < 1e-12);
  REQUIRE(residual(planes[0], lines[0].p_l) == Approx(0.1).margin(1e-12));
  REQUIRE(residual(planes[0], Eigen::Vector3d(3, -4, -1.5)) == Approx(0.1).margin(1e-12));
  REQUIRE(planes[0].p_l == lines[0].p_l);
  // Graded rail: the normal is orthogonal to the rail and in the vertical plane through it; a
  // point on the line or beside it (along x) has no residual, 5 cm above it has 5 cm cos(grade).
  const Eigen::Vector3d u = (lines[1].e2_w - lines[1].e1_w).normalized();
  REQUIRE(std::abs(planes[1].n_w.dot(u)) < 1e-12);
  REQUIRE(std::abs(planes[1].n_w.x()) < 1e-12);
  REQUIRE(planes[1].n_w.norm() == Approx(1.0).margin(1e-12));
  const Eigen::Vector3d on = lines[1].e1_w + 3.0 * u;
  REQUIRE(std::abs(residual(planes[1], on)) < 1e-12);
  REQUIRE(std::abs(residual(planes[1], on + Eigen::Vector3d(0.4, 0, 0))) < 1e-12);
  REQUIRE(residual(planes[1], on + Eigen::Vector3d(0, 0, 0.05)) == Approx(0.05 / std::sqrt(1 + g * g)).margin(1e-12));
}
