// Sensor models: noise statistics, odometer sign and scale, wheel slip, GNSS outages in tunnels,
// outlier rate, clock offsets, dropouts, time order.

#include <cmath>
#include <vector>

#include "raillomer/io/geodesy.h"
#include "raillomer/sim/simulated_stream.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace raillomer::sim {
namespace {

// A standing vehicle for `seconds` (only a dwell phase).
Scenario standing(double seconds) {
  Scenario sc = test::loadPreset("sim-test-straight");
  SpeedPhase dwell;
  dwell.kind = SpeedPhase::Kind::kDwell;
  dwell.duration_s = seconds;
  sc.run.start_speed_mps = 0.0;
  sc.run.phases = {dwell};
  return sc;
}

// GNSS statistics need many epochs, not IMU samples: tick the run at 40 Hz (GNSS at 20 Hz) to
// keep the test fast. The GNSS model does not depend on the IMU rate beyond the tick grid.
void fastTicks(Scenario& sc) {
  sc.rig.imu.rate_hz = 40.0;
  sc.rig.odometer.rate_hz = 20.0;
  sc.rig.gnss.rate_hz = 20.0;
}

double sampleStd(const std::vector<double>& x) {
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  double ss = 0.0;
  for (double v : x) ss += (v - mean) * (v - mean);
  return std::sqrt(ss / static_cast<double>(x.size() - 1));
}

TEST_CASE("IMU and odometer white noise and bias random walks have the configured discrete sigmas", "[sim]") {
  // 250 s at 400 Hz = 100001 IMU samples (25001 odometer samples).
  Scenario sc = standing(250.0);
  sc.rig.odometer.quantization_mps = 0.0;
  SimulatedStream stream(sc);
  const KinematicState ideal = stream.world().trajectory().state(1.0);  // constant while standing
  std::vector<io::GroundTruthState> truth;
  std::vector<double> gyro[3], accel[3], odo, gyro_bias_step, accel_bias_step;
  stream.setGroundTruthSink([&](const io::GroundTruthState& g) { truth.push_back(g); });
  std::size_t n_imu = 0;
  while (auto m = stream.next()) {
    if (const auto* s = std::get_if<io::ImuSample>(&*m)) {
      const io::GroundTruthState& g = truth.at(n_imu++);
      for (int i = 0; i < 3; ++i) {
        gyro[i].push_back(s->gyro_b[i] - ideal.omega_b[i] - g.gyro_bias[i]);
        accel[i].push_back(s->accel_b[i] - ideal.specific_force_b[i] - g.accel_bias[i]);
      }
    } else if (const auto* o = std::get_if<io::OdometerSample>(&*m)) {
      odo.push_back(o->speed);
    }
  }
  for (std::size_t k = 1; k < truth.size(); ++k) {
    gyro_bias_step.push_back(truth[k].gyro_bias.x() - truth[k - 1].gyro_bias.x());
    accel_bias_step.push_back(truth[k].accel_bias.z() - truth[k - 1].accel_bias.z());
  }
  REQUIRE(n_imu == 100001);
  const double rate = sc.rig.imu.rate_hz, dt = 1.0 / rate;
  // The relative standard error of a sample std of N Gaussian draws is 1 / sqrt(2 N): 0.22 % for
  // N = 1e5 and 0.45 % for the 25k odometer samples, so 5 % is > 10 standard errors (never fails by
  // chance) while every plausible discretisation mistake is far outside it (sqrt(dt) instead of
  // sqrt(rate): x400; no sqrt: x20; sqrt(rate / 2): -29 %).
  for (int i = 0; i < 3; ++i) {
    CHECK(sampleStd(gyro[i]) == Approx(sc.rig.imu.gyro_noise_density * std::sqrt(rate)).epsilon(0.05));
    CHECK(sampleStd(accel[i]) == Approx(sc.rig.imu.accel_noise_density * std::sqrt(rate)).epsilon(0.05));
  }
  CHECK(sampleStd(gyro_bias_step) == Approx(sc.rig.imu.gyro_bias_random_walk * std::sqrt(dt)).epsilon(0.05));
  CHECK(sampleStd(accel_bias_step) == Approx(sc.rig.imu.accel_bias_random_walk * std::sqrt(dt)).epsilon(0.05));
  // Standing: the true speed is zero, so the reading is pure noise.
  CHECK(sampleStd(odo) == Approx(sc.rig.odometer.speed_noise_mps).epsilon(0.05));
}

TEST_CASE("running backward the odometer reads negative speed and c * measured = true", "[sim]") {
  Scenario sc = test::loadPreset("sim-test-backward");
  sc.rig.odometer.slip_summer.traction_bursts_per_min = 0.0;  // no slip: check eq. 6 exactly
  sc.rig.odometer.slip_summer.braking_bursts_per_min = 0.0;
  SimulatedStream stream(sc);
  std::vector<OdometerDiagnostics> diag;
  stream.setOdometerDiagnosticsSink([&](const OdometerDiagnostics& d) { diag.push_back(d); });
  std::vector<io::GroundTruthState> truth;
  stream.setGroundTruthSink([&](const io::GroundTruthState& g) { truth.push_back(g); });
  std::vector<double> speeds;
  while (auto m = stream.next()) {
    if (const auto* o = std::get_if<io::OdometerSample>(&*m)) speeds.push_back(o->speed);
  }
  REQUIRE(speeds.size() == diag.size());
  int moving = 0;
  const double sigma = sc.rig.odometer.speed_noise_mps, q = sc.rig.odometer.quantization_mps;
  for (std::size_t i = 0; i < speeds.size(); ++i) {
    if (diag[i].true_speed < -0.5) {
      ++moving;
      CHECK(speeds[i] < 0.0);
    }
    CHECK(diag[i].true_speed <= 1e-9);  // never forward
    // Paper eq. 6: c * measured = true + noise; 5 sigma (+ half a quantisation step scaled by c).
    CHECK(std::abs(diag[i].odom_scale * speeds[i] - diag[i].true_speed) < 5 * sigma * diag[i].odom_scale + q);
  }
  CHECK(moving > 1000);
  // The body x axis points against the motion.
  const io::GroundTruthState& g = truth.back();
  CHECK((g.q_w_b * Eigen::Vector3d::UnitX()).dot(g.v_w) < -0.9 * g.v_w.norm());
}

TEST_CASE("with the lateral rig running forward the odometer reads the positive track speed", "[sim]") {
  Scenario sc = test::loadPreset("sim-test-tunnel");  // lateral rig: B is yawed 90 deg in the vehicle
  sc.rig.odometer.slip_winter.traction_bursts_per_min = 0.0;
  sc.rig.odometer.slip_winter.braking_bursts_per_min = 0.0;
  SimulatedStream stream(sc);
  std::vector<OdometerDiagnostics> diag;
  stream.setOdometerDiagnosticsSink([&](const OdometerDiagnostics& d) { diag.push_back(d); });
  while (stream.next()) {
  }
  REQUIRE(!diag.empty());
  const double v = 100.0 / 3.6;
  for (const OdometerDiagnostics& d : diag) {
    // The odometer point's speed equals the track speed up to the body motion (mm-level
    // irregularities and suspension at ~25 m wavelength: < 0.5 % of the speed).
    CHECK(d.true_speed == Approx(v).epsilon(0.005));
  }
}

TEST_CASE("wheel slip bursts occur only under traction or braking and with the matching sign", "[sim]") {
  Scenario sc = test::loadPreset("sim-test-straight");
  // Many bursts so that the 30 s run has enough of them to check.
  sc.rig.odometer.slip_summer.traction_bursts_per_min = 30.0;
  sc.rig.odometer.slip_summer.braking_bursts_per_min = 30.0;
  SimulatedStream stream(sc);
  const SpeedProfile& profile = stream.world().profile();
  int slipping = 0, sliding = 0;
  bool ok = true;
  double burst_start_accel = 0.0;
  double previous = 0.0;
  stream.setOdometerDiagnosticsSink([&](const OdometerDiagnostics& d) {
    if (d.slip != 0.0 && previous == 0.0) burst_start_accel = profile.acceleration(d.t);
    if (d.slip > 0.0) {
      ++slipping;
      ok = ok && burst_start_accel > 0.0;
    }
    if (d.slip < 0.0) {
      ++sliding;
      ok = ok && burst_start_accel < 0.0;
    }
    previous = d.slip;
  });
  while (stream.next()) {
  }
  CHECK(slipping > 0);
  CHECK(sliding > 0);
  CHECK(ok);
}

TEST_CASE("GNSS gives no fix inside tunnels and degraded fixes near portals and fixes at the antenna", "[sim]") {
  const Scenario sc = test::loadPreset("sim-test-tunnel");
  SimulatedStream stream(sc);
  std::vector<GnssDiagnostics> diag;
  stream.setGnssDiagnosticsSink([&](const GnssDiagnostics& d) { diag.push_back(d); });
  std::vector<io::GnssFix> fixes;
  while (auto m = stream.next()) {
    if (const auto* f = std::get_if<io::GnssFix>(&*m)) fixes.push_back(*f);
  }
  const Track& track = stream.world().track();
  const SpeedProfile& profile = stream.world().profile();
  int inside = 0, near = 0;
  std::size_t emitted = 0;
  const io::LocalEnu enu(sc.origin);
  for (const GnssDiagnostics& d : diag) {
    const bool in = track.inTunnel(profile.chainage(d.t));
    CHECK(d.in_tunnel == in);
    if (in) {
      ++inside;
      CHECK_FALSE(d.emitted);
    }
    if (d.near_portal) ++near;
    if (d.emitted) {
      const io::GnssFix& f = fixes.at(emitted++);
      CHECK(f.t == Approx(d.t));
      // The fix is the true antenna position plus the modelled error (LocalEnu round trip ~1e-9 m).
      const Eigen::Vector3d fix_w = enu.toEnu({f.lat_deg, f.lon_deg, f.height_m});
      CHECK((fix_w - d.true_antenna_w - d.error_w).norm() < 1e-6);
    }
  }
  CHECK(emitted == fixes.size());
  CHECK(inside >= 8);   // 300 m at 27.8 m/s and 1 Hz: 10 epochs
  CHECK(near >= 10);    // 300 m zones either side
  CHECK(fixes.size() + inside == diag.size());
}

TEST_CASE("GNSS multipath outliers occur at the configured rate", "[sim]") {
  Scenario sc = standing(250.0);
  fastTicks(sc);
  sc.rig.gnss.outlier_probability = 0.05;
  SimulatedStream stream(sc);
  int outliers = 0, epochs = 0;
  bool sizes_ok = true;
  stream.setGnssDiagnosticsSink([&](const GnssDiagnostics& d) {
    ++epochs;
    const double horizontal = d.error_w.head<2>().norm();
    // The correlated error is Rayleigh with sigma 1.5 m: P(> 8.5 m) ~ 1e-7, so outliers of
    // 10..50 m appear as 1.5..58.5 m and regular fixes stay below 10 m.
    if (d.outlier) {
      ++outliers;
      sizes_ok = sizes_ok && horizontal > 1.5 && horizontal < 58.5;
    } else {
      sizes_ok = sizes_ok && horizontal < 10.0;
    }
  });
  while (stream.next()) {
  }
  REQUIRE(epochs == 5001);
  // Binomial(5001, 0.05): mean 250, sigma 15.4; accept +-5 sigma.
  CHECK(outliers > 250 - 77);
  CHECK(outliers < 250 + 77);
  CHECK(sizes_ok);
}

TEST_CASE("GNSS error is first-order Gauss-Markov with the configured sigma and correlation", "[sim]") {
  Scenario sc = standing(250.0);
  fastTicks(sc);
  sc.rig.gnss.correlation_time_s = 0.05;  // one epoch: phi = exp(-1) = 0.368
  sc.rig.gnss.outlier_probability = 0.0;
  SimulatedStream stream(sc);
  std::vector<double> east, up;
  stream.setGnssDiagnosticsSink([&](const GnssDiagnostics& d) {
    east.push_back(d.error_w.x());
    up.push_back(d.error_w.z());
  });
  while (stream.next()) {
  }
  REQUIRE(east.size() == 5001);
  double c0 = 0.0, c1 = 0.0;
  for (std::size_t i = 1; i < east.size(); ++i) {
    c0 += east[i] * east[i];
    c1 += east[i] * east[i - 1];
  }
  const double phi = std::exp(-1.0);
  // With lag-1 correlation phi the 5001 samples are worth N (1 - phi) / (1 + phi) ~ 2300
  // independent ones: the sample std has a relative standard error ~ 1.5 % and the lag-1
  // autocorrelation a standard error ~ 0.013; accept 8 % and 0.06 (> 4 standard errors).
  CHECK(sampleStd(east) == Approx(sc.rig.gnss.horizontal_sigma_m).epsilon(0.08));
  CHECK(sampleStd(up) == Approx(sc.rig.gnss.vertical_sigma_m).epsilon(0.08));
  CHECK(c1 / c0 == Approx(phi).margin(0.06));
}

TEST_CASE("GNSS reported covariance is sometimes optimistic by the configured factor", "[sim]") {
  Scenario sc = standing(250.0);
  fastTicks(sc);
  sc.rig.gnss.optimistic_episodes_per_min = 2.0;
  sc.rig.gnss.optimistic_duration_s = 10.0;
  SimulatedStream stream(sc);
  std::vector<GnssDiagnostics> diag;
  stream.setGnssDiagnosticsSink([&](const GnssDiagnostics& d) { diag.push_back(d); });
  std::vector<io::GnssFix> fixes;
  while (auto m = stream.next()) {
    if (const auto* f = std::get_if<io::GnssFix>(&*m)) fixes.push_back(*f);
  }
  REQUIRE(fixes.size() == diag.size());  // no tunnel, no dropouts
  const GnssModelConfig& g = sc.rig.gnss;
  const double nominal = g.reported_sigma_scale * g.horizontal_sigma_m;
  int optimistic = 0;
  for (std::size_t i = 0; i < fixes.size(); ++i) {
    const double reported = std::sqrt(fixes[i].cov_enu(0, 0));
    const double expected = diag[i].optimistic ? g.optimistic_factor * nominal : nominal;
    CHECK(reported == Approx(expected).epsilon(1e-12));
    CHECK(fixes[i].cov_enu(2, 2) == Approx(std::pow(expected / g.horizontal_sigma_m * g.vertical_sigma_m, 2)));
    optimistic += diag[i].optimistic ? 1 : 0;
  }
  // ~ 250 s * 2 / min = 8 episodes of 10 s: about a third of the fixes; at least one episode.
  CHECK(optimistic >= 200);
  CHECK(optimistic < static_cast<int>(fixes.size()));
}

TEST_CASE("streams are merged in time order with their clock offsets and dropouts", "[sim]") {
  Scenario sc = test::loadPreset("sim-test-straight");
  sc.odometer_timing.clock_offset_s = 0.0125;
  sc.gnss_timing.clock_offset_s = -0.3;
  sc.imu_timing.dropout_intervals_s = {{5.0, 6.0}};
  sc.odometer_timing.dropout_rate_per_s = 0.5;
  sc.odometer_timing.dropout_mean_length_s = 0.2;
  SimulatedStream stream(sc);
  double last = -1e9;
  bool ordered = true, odo_on_grid = true, imu_gap_ok = true;
  int n_odo = 0, n_imu = 0;
  std::optional<io::SensorMessage> first;
  while (auto m = stream.next()) {
    if (!first) first = m;
    const double t = io::messageTime(*m);
    ordered = ordered && t >= last;
    last = t;
    if (const auto* o = std::get_if<io::OdometerSample>(&*m)) {
      ++n_odo;
      const double k = (o->t - 0.0125) * 100.0;
      odo_on_grid = odo_on_grid && std::abs(k - std::round(k)) < 1e-6;
    }
    if (const auto* s = std::get_if<io::ImuSample>(&*m)) {
      ++n_imu;
      imu_gap_ok = imu_gap_ok && !(s->t >= 5.0 && s->t <= 6.0);
    }
  }
  CHECK(ordered);
  // Bounded look-ahead: offset spread (0.3125 s) times the message rate (400 + 100 + 2 Hz), plus
  // the messages of one tick.
  CHECK(stream.maxPending() <= static_cast<std::size_t>(0.3125 * 502.0) + 3);
  CHECK(odo_on_grid);
  CHECK(imu_gap_ok);
  REQUIRE(first.has_value());
  CHECK(std::holds_alternative<io::GnssFix>(*first));  // stamped 0.3 s before the first IMU sample
  CHECK(io::messageTime(*first) == Approx(-0.3));
  const int ticks = static_cast<int>(stream.imuTickCount());
  const int odo_all = (ticks - 1) / 4 + 1;            // 100 Hz on the 400 Hz ticks
  CHECK(n_odo < odo_all);                             // some random gaps
  CHECK(n_odo > odo_all * 7 / 10);                    // expected loss ~ 0.2 / (2 + 0.2) = 9 %
  CHECK(n_imu == ticks - 401);                         // [5, 6] s at 400 Hz removed
}

}  // namespace
}  // namespace raillomer::sim
