// Where OLIS applies the odometer's non-holonomic constraints (olis_config.h,
// imu_odometer.nonholonomic_at_track_origin): the simulator's car body is tangent to the track
// at its reference point (the track frame's origin, T_track_l = T_v_b T_b_l), so only there the
// body-frame velocity has no lateral component; the odometer axle, 2 m behind it on the
// longitudinal rig, slides sideways in the body by v x / R in a curve. OLIS takes that point as
// T_b_l T_track_l^-1: this test checks both the claim and that algebra on the true motion.
#include <algorithm>
#include <cmath>

#include "raillomer/sim/scenario.h"
#include "raillomer/sim/simulated_stream.h"

#include "raillomer_catch.h"

TEST_CASE("non-holonomic constraints hold at the track origin, not at an axle off it, in a curve",
          "[pipeline][olis]") {
  const auto scenario = raillomer::sim::loadScenario(
      raillomer::sim::resolveScenarioPath("sim-test-curve", raillomer::sim::defaultConfigDir()));
  const raillomer::sim::SimulatedStream stream(scenario, raillomer::sim::SensorSelection{false, false});
  const auto& traj = stream.world().trajectory();
  const Eigen::Isometry3d T_b_o = stream.calibration().T_b_o;
  const Eigen::Isometry3d T_b_l = stream.calibration().T_b_l;
  const Eigen::Isometry3d T_track_l = scenario.rig.T_v_b * scenario.rig.T_b_l;
  const Eigen::Vector3d p_b_track = (T_b_l * T_track_l.inverse()).translation();
  // The axle's position along the body from the track origin (x of O's origin in the track
  // frame): -2 m on this rig.
  const double x_axle = (T_track_l * T_b_l.inverse() * T_b_o).translation().x();
  REQUIRE(std::abs(x_axle) > 1.0);

  // Velocity of body point p, in O's axes.
  auto velocityInO = [&](const raillomer::sim::KinematicState& st, const Eigen::Vector3d& p_b) {
    const Eigen::Vector3d v_b = st.q_w_b.conjugate() * st.v_w + st.omega_b.cross(p_b);
    return Eigen::Vector3d(T_b_o.rotation().transpose() * v_b);
  };
  // The samples in the full 400 m curve: yaw rate within 5 % of its largest value.
  double max_rate = 0.0;
  for (double t = 0.0; t < 28.0; t += 0.05) max_rate = std::max(max_rate, std::abs(traj.state(t).omega_b.z()));
  REQUIRE(max_rate > 0.03);  // 50 km/h on R = 400 m: 0.035 rad/s
  int n = 0;
  double sum_track = 0.0, sum_axle = 0.0, sum_rigid = 0.0;
  for (double t = 0.0; t < 28.0; t += 0.05) {
    const auto st = traj.state(t);
    if (std::abs(st.omega_b.z()) < 0.95 * max_rate) continue;
    ++n;
    sum_track += velocityInO(st, p_b_track).y();
    sum_axle += velocityInO(st, T_b_o.translation()).y();
    sum_rigid += st.omega_b.z() * x_axle;  // rigid motion: the axle's lateral velocity (O's y = B's y here)
  }
  REQUIRE(n > 20);
  const double mean_track = sum_track / n, mean_axle = sum_axle / n, mean_rigid = sum_rigid / n;
  INFO("mean lateral velocity in the curve: track origin " << mean_track << " m/s, axle " << mean_axle
                                                          << " m/s, omega_z x_axle " << mean_rigid << " m/s");
  // The suspension's sway, roll and the jointed track's irregularities move the body sideways by
  // +-3-4 cm/s at any point (the estimator's lateral slack covers them); averaged over the ~6 s
  // of full curve they leave < 0.5 cm/s. The axle's mean is 2 m x 0.035 rad/s = 0.07 m/s: the
  // constraint at the axle would be wrong by 3x the slack's 1-sigma over a 0.1 s frame.
  CHECK(std::abs(mean_track) < 0.005);
  CHECK(std::abs(mean_axle) > 0.05);
  CHECK(std::abs(mean_axle - mean_rigid) < 0.015);
}
