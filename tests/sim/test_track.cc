// Track geometry: clothoids, circular arcs, cant ramps, vertical curves, rail joints, tunnels.

#include <cmath>

#include "raillomer/sim/track.h"
#include "raillomer_catch.h"

namespace raillomer::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;

// straight 100 | clothoid 120 | arc R 500 left, 200 m, cant 100 mm | clothoid 120 | straight 100
TrackConfig testTrack() {
  TrackConfig c;
  c.start_w = Eigen::Vector3d(10.0, -20.0, 5.0);
  c.start_heading_rad = 30.0 * kPi / 180.0;
  HorizontalElement straight;
  straight.length_m = 100.0;
  HorizontalElement curve;
  curve.kind = HorizontalElement::Kind::kCurve;
  curve.radius_m = 500.0;
  curve.direction = 1;
  curve.length_m = 200.0;
  curve.cant_m = 0.1;
  curve.transition_in_m = 120.0;
  curve.transition_out_m = 120.0;
  c.horizontal = {straight, curve, straight};
  c.start_grade = 0.002;
  c.grade_changes = {GradeChange{300.0, -0.008, 200.0}};
  c.tunnels = {ChainageInterval{"T", 400.0, 500.0}};
  return c;
}

// Local coordinates of a clothoid from zero curvature with parameter A^2 = R L (Fresnel integral
// series; 5 terms are exact to < 1e-15 m for L / A < 0.5).
Eigen::Vector2d clothoidSeries(double L, double A2) {
  const double A4 = A2 * A2, A6 = A4 * A2, A8 = A4 * A4, A10 = A8 * A2, A12 = A8 * A4, A14 = A12 * A2;
  const double x = L - std::pow(L, 5) / (40 * A4) + std::pow(L, 9) / (3456 * A8) - std::pow(L, 13) / (599040 * A12);
  const double y = std::pow(L, 3) / (6 * A2) - std::pow(L, 7) / (336 * A6) + std::pow(L, 11) / (42240 * A10) -
                   std::pow(L, 15) / (9676800 * A14);
  return {x, y};
}

TEST_CASE("curvature is linear in chainage along a clothoid transition and constant on the arc", "[sim]") {
  const Track track(testTrack(), 1);
  REQUIRE(track.length() == Approx(640.0));
  for (double s = 100.0; s <= 220.0; s += 7.5) CHECK(track.curvature(s) == Approx((s - 100.0) / (120.0 * 500.0)).margin(1e-15));
  for (double s = 220.0; s <= 420.0; s += 10.0) CHECK(track.curvature(s) == Approx(1.0 / 500.0).epsilon(1e-12));
  for (double s = 420.0; s <= 540.0; s += 7.5) CHECK(track.curvature(s) == Approx((540.0 - s) / (120.0 * 500.0)).margin(1e-15));
  CHECK(track.curvature(50.0) == 0.0);
  CHECK(track.curvature(600.0) == 0.0);
}

TEST_CASE("the clothoid end point matches the Fresnel-integral series", "[sim]") {
  const TrackConfig cfg = testTrack();
  const Track track(cfg, 1);
  const double L = 120.0, A2 = 500.0 * L;
  const Eigen::Vector2d start = track.planPosition(100.0);
  const double psi0 = cfg.start_heading_rad;
  const Eigen::Rotation2Dd R(psi0);
  const Eigen::Vector2d expected = start + R * clothoidSeries(L, A2);
  // The quadrature is exact to ~1e-13 m here; 1e-9 m leaves room for round-off at 600 m.
  CHECK((track.planPosition(100.0 + L) - expected).norm() < 1e-9);
  CHECK(track.heading(100.0 + L) == Approx(psi0 + L * L / (2 * A2)).epsilon(1e-14));
  // Half-way along the clothoid as well.
  CHECK((track.planPosition(160.0) - (start + R * clothoidSeries(60.0, A2))).norm() < 1e-9);
}

TEST_CASE("the circular arc matches fine numerical integration of the heading", "[sim]") {
  const Track track(testTrack(), 1);
  // Simpson's rule on (cos psi, sin psi) over the arc with 20000 panels: error ~ L h^4 k^4 / 180,
  // < 1e-15 m, so any difference is the closed form's.
  const double a = 220.0, b = 420.0;
  const int n = 20000;
  const double h = (b - a) / n;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int i = 0; i <= n; ++i) {
    const double w = (i == 0 || i == n) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    const double psi = track.heading(a + i * h);
    sum += w * Eigen::Vector2d(std::cos(psi), std::sin(psi));
  }
  const Eigen::Vector2d numeric = track.planPosition(a) + sum * h / 3.0;
  CHECK((track.planPosition(b) - numeric).norm() < 1e-9);
}

TEST_CASE("position and heading and curvature are continuous at element joints", "[sim]") {
  const Track track(testTrack(), 1);
  const double eps = 1e-6;  // m either side of the joint
  for (double joint : {100.0, 220.0, 420.0, 540.0}) {
    INFO("joint at " << joint << " m");
    // Moving 2 eps along the track moves the point by 2 eps (to 1e-12 relative) ...
    CHECK((track.planPosition(joint + eps) - track.planPosition(joint - eps)).norm() == Approx(2 * eps).epsilon(1e-6));
    // ... and turns the heading by at most kappa_max * 2 eps; curvature has no jump (clothoids).
    CHECK(std::abs(track.heading(joint + eps) - track.heading(joint - eps)) <= 2 * eps / 500.0 + 1e-15);
    CHECK(std::abs(track.curvature(joint + eps) - track.curvature(joint - eps)) <= 2 * eps / (120.0 * 500.0) + 1e-15);
    CHECK(std::abs(track.cant(joint + eps) - track.cant(joint - eps)) <= 2 * eps * 0.1 / 120.0 + 1e-15);
  }
}

TEST_CASE("cant ramps linearly along each transition and is full on the arc and rolls the track", "[sim]") {
  const Track track(testTrack(), 1);
  for (double s = 100.0; s <= 220.0; s += 10.0) CHECK(track.cant(s) == Approx(0.1 * (s - 100.0) / 120.0).margin(1e-15));
  for (double s = 220.0; s <= 420.0; s += 20.0) CHECK(track.cant(s) == Approx(0.1));
  CHECK(track.cant(480.0) == Approx(0.05));
  CHECK(track.cant(50.0) == 0.0);
  // Left-hand curve: the right (outer) rail is higher by exactly the cant.
  const double s = 300.0;
  CHECK(track.cantRoll(s) == Approx(-std::asin(0.1 / 1.5)));
  const double dz = track.railHead(s, RailSide::kRight).z() - track.railHead(s, RailSide::kLeft).z();
  // On a grade the rail-head line is also pitched, which changes dz only through cos(pitch) ~ 1e-5.
  CHECK(dz == Approx(0.1).epsilon(1e-4));
  CHECK((track.railHead(s, RailSide::kLeft) - track.railHead(s, RailSide::kRight)).norm() == Approx(1.5));
  // The mean cant between bogies rounds the ramp's kink but equals the cant away from it.
  CHECK(track.meanCant(300.0, 5.0) == Approx(0.1));
  CHECK(track.meanCant(160.0, 5.0) == Approx(track.cant(160.0)));
  // Over [95, 105] m: (1 / 10 m) * integral_0^5 (0.1 / 120) u du.
  CHECK(track.meanCant(100.0, 5.0) == Approx(0.1 / 120.0 * 12.5 / 10.0).epsilon(1e-12));
}

TEST_CASE("vertical curves are parabolas tangent to both grades", "[sim]") {
  const Track track(testTrack(), 1);
  const double g1 = 0.002, g2 = -0.008, pvi = 300.0, L = 200.0;
  // Grade linear through the curve, constant outside.
  CHECK(track.grade(100.0) == Approx(g1));
  CHECK(track.grade(500.0) == Approx(g2));
  for (double s = 200.0; s <= 400.0; s += 25.0) CHECK(track.grade(s) == Approx(g1 + (g2 - g1) * (s - 200.0) / L).margin(1e-15));
  CHECK(track.verticalCurvature(300.0) == Approx((g2 - g1) / L));
  // Elevation at the PVI is the tangents' intersection minus (g1 - g2) L / 8 (parabola offset).
  const double z_tangent = 5.0 + g1 * pvi;
  CHECK(track.elevation(pvi) == Approx(z_tangent + (g2 - g1) * L / 8.0).epsilon(1e-14));
  // Continuous at the curve ends; the chord slope equals the grade inside a parabola.
  CHECK(track.elevation(200.0 + 1e-7) - track.elevation(200.0 - 1e-7) == Approx(2e-7 * g1).margin(1e-13));
  CHECK(track.chordGrade(300.0, 5.0) == Approx(track.grade(300.0)).margin(1e-14));
  CHECK(track.chordGrade(50.0, 5.0) == Approx(g1).margin(1e-14));
}

TEST_CASE("rail joints dip every spacing on jointed track and not on welded track", "[sim]") {
  TrackConfig cfg = testTrack();
  cfg.joints.enabled = true;
  cfg.joints.spacing_m = 25.0;
  cfg.joints.dip_m = 0.001;
  cfg.joints.width_m = 0.3;
  const Track jointed(cfg, 1);
  for (int k = 0; k < 20; ++k) {
    CHECK(jointed.jointDip(25.0 * k) == Approx(-0.001));
    CHECK(std::abs(jointed.jointDip(25.0 * k + 12.5)) < 1e-12);
  }
  cfg.joints.enabled = false;
  const Track welded(cfg, 1);
  CHECK(welded.jointDip(50.0) == 0.0);
}

TEST_CASE("track irregularities have the configured RMS and depend on the seed", "[sim]") {
  TrackConfig cfg = testTrack();
  cfg.irregularity.vertical_rms_m = 0.002;
  cfg.irregularity.lateral_rms_m = 0.001;
  cfg.irregularity.components = 4;
  const Track a(cfg, 7), b(cfg, 8);
  double sum2 = 0.0, diff = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double s = 0.1 * i;  // 20 km: >= 400 periods of the longest 50 m wavelength
    sum2 += std::pow(a.irregularity(s).y(), 2);
    diff = std::max(diff, std::abs(a.irregularity(s).x() - b.irregularity(s).x()));
  }
  // Equal-amplitude sinusoids: the RMS over many periods is exact up to beat terms ~ 1 / periods.
  CHECK(std::sqrt(sum2 / n) == Approx(0.002).epsilon(0.03));
  CHECK(diff > 1e-4);
}

TEST_CASE("tunnels and portal distances follow the chainage intervals", "[sim]") {
  const Track track(testTrack(), 1);
  CHECK(track.inTunnel(450.0));
  CHECK_FALSE(track.inTunnel(399.0));
  CHECK_FALSE(track.inTunnel(501.0));
  CHECK(track.distanceToPortal(380.0) == Approx(20.0));
  CHECK(track.distanceToPortal(460.0) == Approx(40.0));
}

}  // namespace
}  // namespace raillomer::sim
