// The ideal IMU signals are the derivatives of the ground-truth pose: integrating the noiseless
// IMU from a true initial state reproduces the ground truth.

#include <cmath>

#include "raillomer/sim/simulated_stream.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace raillomer::sim {
namespace {

struct NavState {
  Eigen::Quaterniond q;
  Eigen::Vector3d v, p;
};
struct NavDerivative {
  Eigen::Vector4d dq;  // coefficients x y z w
  Eigen::Vector3d dv, dp;
};

NavDerivative derivative(const NavState& s, const Eigen::Vector3d& omega_b, const Eigen::Vector3d& f_b, double g) {
  NavDerivative d;
  const Eigen::Quaterniond w(0.0, omega_b.x(), omega_b.y(), omega_b.z());
  d.dq = 0.5 * (s.q * w).coeffs();
  d.dv = s.q * f_b - Eigen::Vector3d(0.0, 0.0, g);
  d.dp = s.v;
  return d;
}

NavState advance(const NavState& s, const NavDerivative& d, double h) {
  NavState o;
  o.q = Eigen::Quaterniond(Eigen::Vector4d(s.q.coeffs() + h * d.dq));
  o.v = s.v + h * d.dv;
  o.p = s.p + h * d.dp;
  return o;
}

// RK4 over 2 IMU periods: samples k, k+1, k+2 give the rates at the start, middle and end.
NavState rk4(const NavState& s, const KinematicState& a, const KinematicState& m, const KinematicState& b,
             double h, double g) {
  const NavDerivative k1 = derivative(s, a.omega_b, a.specific_force_b, g);
  const NavDerivative k2 = derivative(advance(s, k1, h / 2), m.omega_b, m.specific_force_b, g);
  const NavDerivative k3 = derivative(advance(s, k2, h / 2), m.omega_b, m.specific_force_b, g);
  const NavDerivative k4 = derivative(advance(s, k3, h), b.omega_b, b.specific_force_b, g);
  NavState o;
  o.q = Eigen::Quaterniond(Eigen::Vector4d(s.q.coeffs() + h / 6 * (k1.dq + 2 * k2.dq + 2 * k3.dq + k4.dq))).normalized();
  o.v = s.v + h / 6 * (k1.dv + 2 * k2.dv + 2 * k3.dv + k4.dv);
  o.p = s.p + h / 6 * (k1.dp + 2 * k2.dp + 2 * k3.dp + k4.dp);
  return o;
}

struct IntegrationError {
  double position_m = 0.0, velocity_mps = 0.0, attitude_rad = 0.0;
};

IntegrationError integrateWindow(const Trajectory& traj, double rate_hz, double t0, double seconds, double g) {
  const double dt = 1.0 / rate_hz;
  const long k0 = std::lround(t0 * rate_hz);
  const long steps = std::lround(seconds * rate_hz / 2);
  KinematicState a = traj.state(k0 * dt);
  NavState s{a.q_w_b, a.v_w, a.p_w_b};
  IntegrationError worst;
  for (long i = 0; i < steps; ++i) {
    const long k = k0 + 2 * i;
    const KinematicState m = traj.state((k + 1) * dt);
    const KinematicState b = traj.state((k + 2) * dt);
    s = rk4(s, a, m, b, 2 * dt, g);
    worst.position_m = std::max(worst.position_m, (s.p - b.p_w_b).norm());
    worst.velocity_mps = std::max(worst.velocity_mps, (s.v - b.v_w).norm());
    worst.attitude_rad = std::max(worst.attitude_rad, b.q_w_b.angularDistance(s.q));
    a = b;
  }
  return worst;
}

void checkPreset(const std::string& name, double t0) {
  Scenario sc = test::loadPreset(name);
  test::makeNoiseless(sc);
  const World world(sc);
  const IntegrationError e = integrateWindow(world.trajectory(), sc.rig.imu.rate_hz, t0, 10.0, sc.rig.gravity_mps2);
  INFO(name << " from t = " << t0 << " s: position " << e.position_m << " m, velocity " << e.velocity_mps
            << " m/s, attitude " << e.attitude_rad << " rad");
  // Tolerances. The body attitude is C1 (bogie-averaged cant and grade), so the ideal angular
  // rate is continuous and RK4 on 400 Hz samples (h = 5 ms) integrates it to ~1e-9 rad; the
  // brief's bound 1e-4 rad would hide a real frame bug only above ~0.006 deg, so we ask 1e-6 rad.
  // The acceleration still has finite jumps (jerk steps at speed-phase ends, vertical-curve ends,
  // rounded cant-ramp ends) and short rail-joint spikes (~4 m/s^2 over ~20 ms); RK4 on samples
  // mis-integrates a jump of da by up to ~h da / 2 ~ 1e-4 m/s per event for da ~ 0.04 m/s^2, and
  // the 5-point differences add ~1e-4 m/s^2 at the spikes. Hence velocity < 5e-4 m/s and
  // position < 2 mm over 10 s (a velocity error of 1e-4 m/s held for 10 s is 1 mm).
  CHECK(e.attitude_rad < 1e-6);
  CHECK(e.velocity_mps < 5e-4);
  CHECK(e.position_m < 2e-3);
}

TEST_CASE("noiseless IMU integrated with RK4 reproduces the ground truth through a clothoid and a canted curve",
          "[sim]") {
  checkPreset("sim-test-curve", 0.0);   // straight into the transition, rail joints
  checkPreset("sim-test-curve", 9.0);   // transition ramp, canted arc
  checkPreset("sim-test-curve", 18.0);  // arc, exit transition, vertical curve
}

TEST_CASE("noiseless IMU integration matches the ground truth when running backward and accelerating", "[sim]") {
  checkPreset("sim-test-backward", 1.0);
  checkPreset("sim-test-backward", 15.0);
}

TEST_CASE("noiseless IMU integration matches the ground truth with the lateral rig on a high-speed curve", "[sim]") {
  checkPreset("sim-test-tunnel", 5.0);
}

TEST_CASE("a standing vehicle's ideal IMU reads gravity on the up axis and zero rate", "[sim]") {
  Scenario sc = test::loadPreset("sim-test-straight");  // dwells for the first 2 s
  const World world(sc);
  const KinematicState st = world.trajectory().state(1.0);
  // Exact zeros are expected (the pose is constant during a dwell), up to the round-off of the
  // 5-point differences on positions of ~30 m: 64 eps 30 / (12 h^2) ~ 4e-8 m/s^2.
  CHECK(st.v_w.norm() < 1e-9);
  CHECK(st.omega_b.norm() < 1e-9);
  const Eigen::Vector3d f_w = st.q_w_b * st.specific_force_b;
  CHECK(f_w.z() == Approx(sc.rig.gravity_mps2).margin(1e-6));
  CHECK(f_w.head<2>().norm() < 1e-6);
}

TEST_CASE("in a canted curve below balance speed the rails push the body outward by the cant deficiency", "[sim]") {
  Scenario sc = test::loadPreset("sim-test-curve");  // 50 km/h, R 400 m left, cant 120 mm
  sc.track.irregularity.vertical_rms_m = sc.track.irregularity.lateral_rms_m = 0.0;
  sc.track.irregularity.cross_level_rms_m = 0.0;
  sc.track.joints.enabled = false;
  sc.suspension.bounce_m = sc.suspension.sway_m = sc.suspension.roll_rad = sc.suspension.pitch_rad = 0.0;
  const World world(sc);
  const double v = 50.0 / 3.6, R = 400.0, phi = std::asin(0.12 / 1.5), g = sc.rig.gravity_mps2;
  // Chainage 350 m: on the arc (180..380 m), past the vertical curve (190..310 m), farther than
  // half the bogie spacing from both.
  const double t = (350.0 - 20.0) / v;
  REQUIRE(world.track().curvature(world.profile().chainage(t)) == Approx(1.0 / R));
  const KinematicState st = world.trajectory().state(t);
  // Body (= IMU, longitudinal rig) rolled left-down by phi; centripetal v^2 / R to the left.
  // Expected: f_y = v^2/R cos(phi) - g sin(phi) (< 0: outward), f_z = g cos(phi) + v^2/R sin(phi),
  // up to the grade (8 per mille here: cos ~ 1 - 3e-5) and the IMU lever arm (~1e-5 m/s^2).
  const double ac = v * v / R;
  CHECK(st.specific_force_b.y() == Approx(ac * std::cos(phi) - g * std::sin(phi)).margin(2e-3));
  CHECK(st.specific_force_b.z() == Approx(g * std::cos(phi) + ac * std::sin(phi)).margin(2e-3));
  CHECK(st.specific_force_b.y() < 0.0);
  // Yaw rate v / R about the body's (tilted) up axis.
  CHECK(st.omega_b.z() == Approx(v / R * std::cos(phi)).epsilon(1e-3));
}

}  // namespace
}  // namespace raillomer::sim
