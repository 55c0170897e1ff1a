// The OLIS initializer recovers roll and pitch while moving: inside a canted curve on a vertical
// curve (sim-test-curve), and accelerating backward on a grade (sim-test-backward). The static
// assumption (no odometer) is shown to fail in the same places, so the tests can fail.
#include <cmath>
#include <vector>

#include "raillomer/pipeline/olis_initializer.h"
#include "raillomer/sim/scenario.h"
#include "raillomer/sim/simulated_stream.h"
#include "raillomer_catch.h"

namespace {

using raillomer::pipeline::GravityInitOptions;
using raillomer::pipeline::GravityInitResult;
using raillomer::pipeline::initializeGravity;
using raillomer::pipeline::tiltError;

constexpr double kRadToDeg = 180.0 / M_PI;

struct Recorded {
  std::vector<raillomer::io::ImuSample> imu;
  std::vector<raillomer::io::OdometerSample> odo;
  raillomer::io::GroundTruthState truth;  // at t_b
  GravityInitOptions options;
};

// The initializer's span (as config/olis.yaml): 2 s.
constexpr double kSpanS = 2.0;

// Streams a scenario (IMU, odometer, GNSS only) and keeps [t_b - span - 0.2 s, t_b + 0.2 s].
Recorded record(const std::string& preset, double t_b) {
  const auto scenario = raillomer::sim::loadScenario(
      raillomer::sim::resolveScenarioPath(preset, raillomer::sim::defaultConfigDir()));
  raillomer::sim::SimulatedStream stream(scenario);
  Recorded r;
  double best_dt = 1e9;
  stream.setGroundTruthSink([&](const raillomer::io::GroundTruthState& s) {
    if (std::abs(s.t - t_b) < best_dt) {
      best_dt = std::abs(s.t - t_b);
      r.truth = s;
    }
  });
  while (auto m = stream.next()) {
    const double t = raillomer::io::messageTime(*m);
    if (t > t_b + 0.2) break;
    if (t < t_b - kSpanS - 0.2) continue;
    if (auto* s = std::get_if<raillomer::io::ImuSample>(&*m)) r.imu.push_back(*s);
    if (auto* s = std::get_if<raillomer::io::OdometerSample>(&*m)) r.odo.push_back(*s);
  }
  const auto& cal = stream.calibration();
  r.options.duration_s = kSpanS;
  r.options.speed_average_s = 0.1;
  r.options.stationary_speed_mps = 0.05;
  r.options.gravity_mps2 = cal.gravity;
  r.options.R_b_o = cal.T_b_o.rotation();
  r.options.p_b_o = cal.T_b_o.translation();
  return r;
}

}  // namespace

// Tolerance 0.15 deg (2.6 mrad). Error budget of the odometer-aided estimate over the 2 s span:
// the body's bounce and sway velocity on its springs (4 mm / 3 mm at an 18 m wavelength: ~2 cm/s
// at 50 km/h), which the non-holonomic odometer model does not see, enters as the difference of
// the two end velocities / 2 s: up to 0.02 m/s^2 = 2 mrad; the unknown odometer scale (2 % off
// in these rigs) times the velocity change over the span (~0.5 m/s in the curve's rotating
// frame) / 2 s / 9.81: 0.5 mrad; the accelerometer turn-on bias (100 ug): 0.1 mrad.
constexpr double kTiltToleranceDeg = 0.15;
// The static assumption must be off by more than this where the test claims it fails (deg): far
// above the tolerance, far below the expected error (2.8 deg in the curve, 4.7 deg accelerating).
constexpr double kStaticFailsDeg = 1.0;

TEST_CASE("initializer recovers roll and pitch moving inside a canted curve on a vertical curve",
          "[pipeline][olis]") {
  // sim-test-curve at t = 15 s: chainage ~228 m, inside the 400 m curve with 120 mm cant (roll
  // ~4.6 deg) and on the vertical curve from -3 to +8 permille, at 50 km/h.
  Recorded r = record("sim-test-curve", 15.0);
  r.options.use_odometer = true;
  const GravityInitResult est = initializeGravity(r.imu, r.odo, 15.0, r.options);
  INFO(est.summary());
  const double err_deg = tiltError(est.q_w_b, r.truth.q_w_b) * kRadToDeg;
  INFO("tilt error " << err_deg << " deg");
  CHECK_FALSE(est.stationary);
  CHECK(err_deg < kTiltToleranceDeg);
  // The true attitude is far from level (so that the test means something).
  CHECK(tiltError(Eigen::Quaterniond::Identity(), r.truth.q_w_b) * kRadToDeg > 3.0);
  // Velocity: the odometer speed in W (the 2 % scale error of the rig allowed: 0.3 m/s at 13.9 m/s).
  CHECK((est.v_w.norm() - r.truth.v_w.norm()) == Approx(0.0).margin(0.35));

  r.options.use_odometer = false;
  const GravityInitResult naive = initializeGravity(r.imu, r.odo, 15.0, r.options);
  INFO(naive.summary());
  CHECK(tiltError(naive.q_w_b, r.truth.q_w_b) * kRadToDeg > kStaticFailsDeg);
}

TEST_CASE("initializer recovers roll and pitch accelerating backward on a grade", "[pipeline][olis]") {
  // sim-test-backward at t = 8 s: accelerating backward (negative odometer speed) on a 5
  // permille grade, after a 2 s dwell.
  Recorded r = record("sim-test-backward", 8.0);
  r.options.use_odometer = true;
  const GravityInitResult est = initializeGravity(r.imu, r.odo, 8.0, r.options);
  INFO(est.summary());
  const double err_deg = tiltError(est.q_w_b, r.truth.q_w_b) * kRadToDeg;
  INFO("tilt error " << err_deg << " deg");
  CHECK(est.speed_mps < -1.0);  // moving backward
  CHECK(err_deg < kTiltToleranceDeg);

  r.options.use_odometer = false;
  const GravityInitResult naive = initializeGravity(r.imu, r.odo, 8.0, r.options);
  CHECK(tiltError(naive.q_w_b, r.truth.q_w_b) * kRadToDeg > kStaticFailsDeg);
}

TEST_CASE("initializer detects standing still and takes the gyroscope bias from it", "[pipeline][olis]") {
  // sim-test-straight ends with a 3 s dwell at the Halt station: span [27.5, 29.5] s.
  Recorded r = record("sim-test-straight", 29.5);
  r.options.use_odometer = true;
  const GravityInitResult est = initializeGravity(r.imu, r.odo, 29.5, r.options);
  INFO(est.summary());
  REQUIRE(est.stationary);
  CHECK(est.v_w.norm() == 0.0);
  // The mean gyro over 2 s is the bias to within the averaged white noise: density 0.007
  // deg/s/sqrt(Hz) = 1.22e-4 rad/s/sqrt(Hz) over 2 s gives 8.6e-5 rad/s per axis; bound 3 sigma
  // on the 3-D norm (3 * 8.6e-5 * sqrt(3) = 4.5e-4 rad/s).
  CHECK((est.gyro_bias - r.truth.gyro_bias).norm() < 4.5e-4);
  CHECK(tiltError(est.q_w_b, r.truth.q_w_b) * kRadToDeg < kTiltToleranceDeg);
}
