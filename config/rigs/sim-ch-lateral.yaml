# Simulator rig: high-speed-line maintenance vehicle, sensors mounted laterally (paper Fig. 4b):
# the sensor plate is on the vehicle's side, the IMU is turned by 90 degrees about z (its x axis
# points to the vehicle's left, its y axis to the vehicle's rear); LiDAR and camera still look
# along the vehicle's front. Keys and frames as in sim-hq-longitudinal.yaml; all required.
name: sim-ch-lateral
gravity_mps2: 9.80665
mounting:
  T_v_b: {translation_m: [0.5, 1.2, 1.8], rpy_deg: [0.0, 0.0, 90.0]}
  # odometer axle at V [-4.0, 0, 0.45]: in B = R_b_v (p_v_o - p_v_b); O x = vehicle front = -B y
  T_b_o: {translation_m: [-1.2, 4.5, -1.35], rpy_deg: [0.0, 0.0, -90.0]}
  p_b_ant_m: [-1.2, -1.0, 2.4]
  T_b_l: {translation_m: [0.0, -0.3, 0.1], rpy_deg: [0.0, 0.0, -90.0]}
  T_b_c: {translation_m: [0.1, -0.3, 0.1], rpy_deg: [-90.0, 0.0, 180.0]}
imu:
  rate_hz: 400
  gyro_noise_density_deg_s_rthz: 0.007
  accel_noise_density_ug_rthz: 60
  gyro_bias_random_walk_deg_h_rts: 0.25    # as sim-hq-longitudinal.yaml
  accel_bias_random_walk_ug_rts: 0.45
  gyro_bias_initial_sigma_deg_h: 20
  accel_bias_initial_sigma_ug: 100
odometer:
  rate_hz: 50
  speed_noise_mps: 0.02
  quantization_mps: 0.01
  scale_mean: 0.985
  scale_sigma: 0.005
  scale_correlation_time_s: 600
  slip:
    summer: {traction_bursts_per_min: 0.2, braking_bursts_per_min: 0.3, min_accel_mps2: 0.05,
             duration_min_s: 0.5, duration_max_s: 2.0, slip_min: 0.03, slip_max: 0.10,
             slide_min: 0.05, slide_max: 0.20}
    winter: {traction_bursts_per_min: 3.0, braking_bursts_per_min: 4.0, min_accel_mps2: 0.05,
             duration_min_s: 0.5, duration_max_s: 4.0, slip_min: 0.05, slip_max: 0.30,
             slide_min: 0.10, slide_max: 0.50}
gnss:
  rate_hz: 1
  horizontal_sigma_m: 2.0
  vertical_sigma_m: 4.0
  correlation_time_s: 60
  reported_sigma_scale: 1.0
  optimistic: {episodes_per_min: 0.5, duration_s: 30, factor: 0.25}
  outliers: {probability: 0.02, min_m: 10, max_m: 50}
  portal: {zone_m: 300, sigma_factor: 3.0, outlier_probability: 0.15}
lidar:                           # Livox-Horizon-like (issue 5)
  rate_hz: 10                    # frames of 0.1 s; must divide the IMU rate
  points_per_second: 240000      # point slots (returns + misses)
  fov_horizontal_deg: 81.7
  fov_vertical_deg: 25.1
  range_noise_m: 0.02            # 1-sigma
  angular_noise_deg: 0.05        # 1-sigma per axis
  min_range_m: 0.5
  max_range_10pct_m: 90          # max range ~ 90 m * sqrt(reflectivity / 10 %): ~255 m at 80 %
  max_range_cap_m: 260
camera:                          # global shutter, 8-bit gray (test size; 1280 x 1024 also works)
  rate_hz: 10                    # must divide the IMU rate
  width_px: 640
  height_px: 512
  fx_px: 480
  fy_px: 480
  cx_px: 319.5
  cy_px: 255.5
  distortion_k1_k2_p1_p2: [-0.10, 0.02, 0.0, 0.0]   # radial-tangential, OpenCV order
  exposure_day_s: 0.002
  exposure_night_s: 0.02
  motion_blur: false             # true: average blur_samples renders over the exposure
  blur_samples: 5
  noise_sigma_day: 2.0           # gray levels, 1-sigma
  noise_sigma_night: 6.0
  headlight_range_m: 80
  max_render_range_m: 300
