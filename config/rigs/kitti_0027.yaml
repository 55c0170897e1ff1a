# KITTI raw 2011_10_03_drive_0027 OXTS RT3003 (../shared/data/kitti_raw_2011_10_03_drive_0027_oxts_sync):
# the synced 10 Hz OXTS IMU (ax..az, wx..wz in B = x forward, y left, z up; +9.8 on z at rest),
# the forward speed vf as the odometer, and lat/lon/alt as GNSS fixes. Every key is required.
name: kitti-0027-oxts
gravity_mps2: 9.807                        # |a| in the stationary frames (SOURCE.md check 2)
imu:
  # The RT3003 is tactical grade, but the synced file holds one sample per 0.1 s (no
  # anti-aliasing): the white densities are set by the 10 Hz sampling of car motion, not by the
  # sensor. A sample-to-sample accel error of ~0.1 m/s^2 at 10 Hz is 0.1 * sqrt(0.1) = 0.03.
  accel_noise_density_mps2_rthz: 0.03
  gyro_noise_density_radps_rthz: 2.0e-3    # d(yaw)/dt vs wu rms 0.019 rad/s at 10 Hz (check 1) -> ~0.006, partly quantisation
  accel_bias_random_walk_mps3_rthz: 1.0e-3
  gyro_bias_random_walk_radps2_rthz: 1.0e-5
odometer:
  # vf is the OXTS forward speed along the earth surface at the IMU: O = B, x along x.
  rpy_b_o_deg: [0.0, 0.0, 0.0]
  p_b_o_m: [0.0, 0.0, 0.0]
  speed_noise_density_mps_rthz: 0.02       # vel_accuracy 0.012-0.062 m/s per 0.1 s sample
  lateral_noise_density_mps_rthz: 0.1      # sideslip of a car in residential turns
  vertical_noise_density_mps_rthz: 0.05
  scale_random_walk_rts: 1.0e-5            # vf has no wheel-radius error; scale stays near 1
gnss:
  latency_s: 0.0                           # the OXTS solution is stamped at its own time
  p_b_ant_m: [0.0, 0.0, 0.0]               # lat/lon/alt are of the IMU (the OXTS applies its lever arm)
  horizontal_sigma_m: 0.1                  # median pos_accuracy 0.10 m (RTK float/fixed)
  vertical_sigma_m: 0.2
estimator:
  keyframe_interval_s: 1.0
  window_keyframes: 15                     # spans at least one decimated fix (every 10 s)
  max_iterations: 10
  max_solve_time_s: 0.5
  linear_solver: DENSE_SCHUR
  initial_sigma:                           # around the OXTS state at the first fix
    position_m: 0.1
    rotation_deg: 0.2
    velocity_mps: 0.05
    accel_bias_mps2: 0.1
    gyro_bias_radps: 0.002
    odom_scale: 0.01
