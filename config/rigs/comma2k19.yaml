# comma2k19 RAV4 segment (../shared/data/comma2k19_rav4_highway_imu_can_gnss_60s): EON phone IMU,
# CAN wheel speed, u-blox fixes. Read by pipeline::loadInertialGnssRig; every key is required.
# Frames: B = the EON device frame D (forward, right, down; the accelerometer reads about
# (0, 0, -9.8) at rest, i.e. +g on the up axis -z). The reference poses are of the road camera
# (also FRD, 0.68 deg from D, same phone): B and the reference frame are taken as one.
name: comma2k19-rav4
gravity_mps2: 9.7996          # normal gravity at 37.7 deg N, 32 m ellipsoidal (SOURCE.md check 3)
imu:
  # Phone-class MEMS on a windscreen mount. The white densities are vibration dominated: SOURCE.md
  # check 3 finds 0.18-0.27 m/s^2 rms accelerometer residuals at 50 ms smoothing, i.e. about
  # 0.2 * sqrt(0.05) = 0.045 m/s^2/sqrt(Hz); half of that is used for the white part, the rest
  # being real motion the reference smooths away.
  accel_noise_density_mps2_rthz: 0.02
  gyro_noise_density_radps_rthz: 1.0e-3      # 3-4 mrad/s rms against the reference at 20 Hz
  accel_bias_random_walk_mps3_rthz: 1.0e-3   # lets b_a move ~0.01 m/s^2 over a 60 s run
  gyro_bias_random_walk_radps2_rthz: 1.0e-5  # b_g ~1e-4 rad/s over 60 s (residual 5.6e-4 is a constant)
odometer:
  # CAN car_speed (mean of the 4 wheels). O's x axis is the car's direction of travel. The phone
  # is mounted pitched down: in the reference camera frame (FRD, 0.68 deg from B) the reference
  # velocity points 3.77 deg up (std 0.27) and 0.82 deg right (std 0.10) of x over the segment
  # (SOURCE.md check 2's cos 0.998; computed from groundtruth_pose_ecef.csv as atan2(v_d, v_f)
  # and atan2(v_r, v_f) with v_c = R(q)^T v_ecef). With R_b_o = Rz(yaw) Ry(pitch) Rx(roll),
  # x_o in B = (cos y cos p, sin y cos p, -sin p): pitch +3.77, yaw +0.82. Left at identity, the
  # non-holonomic rows tilt the estimated pitch by 3.8 deg and the accelerometer x bias absorbs
  # g sin(3.8 deg) = 0.64 m/s^2. The wheel-to-phone lever arm is not calibrated (O's origin = B's);
  # on a nearly straight highway its term is below 0.05 m/s (yaw rate <= 0.042 rad/s).
  rpy_b_o_deg: [0.0, 3.77, 0.82]
  p_b_o_m: [0.0, 0.0, 0.0]
  speed_noise_density_mps_rthz: 0.05       # CAN speed quantization (0.01 m/s) and 0.003-0.005 scale jitter at 17 m/s
  lateral_noise_density_mps_rthz: 0.1      # non-holonomic slack: mount misalignment of a degree at 17 m/s
  vertical_noise_density_mps_rthz: 0.1     # and suspension motion
  scale_random_walk_rts: 1.0e-4            # tyre radius drift; constant within a minute
gnss:
  latency_s: 0.06                          # u-blox fix stamps lag the boot clock (SOURCE.md check 5)
  p_b_ant_m: [0.0, 0.0, 0.0]               # not separable from the fix bias here (SOURCE.md)
  horizontal_sigma_m: 0.5                  # scatter 0.25 m after latency removal plus a ~0.5 m offset
  vertical_sigma_m: 1.0                    # vertical std 0.41 m plus a 1.06 m offset
estimator:
  keyframe_interval_s: 0.5
  window_keyframes: 10
  max_iterations: 10
  max_solve_time_s: 0.5
  linear_solver: DENSE_SCHUR
  initial_sigma:                           # around the reference state at t0
    position_m: 2.0                        # the fixes are offset 1.7 m from the reference
    rotation_deg: 1.0
    velocity_mps: 0.1
    accel_bias_mps2: 0.3                   # phone accelerometer, SOURCE.md finds ~0.14 on z
    gyro_bias_radps: 0.005
    odom_scale: 0.05                       # a 5 % unknown wheel-radius error
