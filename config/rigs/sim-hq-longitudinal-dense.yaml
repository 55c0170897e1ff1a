# Simulator rig: sim-hq-longitudinal with a LiDAR of twice the slot rate (480,000 slots/s): ~25k
# returns per 0.1 s frame in open country, the load at which OLIS's per-scan time is judged
# (benchmarks/RESULTS.md, "OLIS speed"). Every other key as in sim-hq-longitudinal.yaml.
# Simulator rig: general-speed maintenance vehicle, sensors mounted longitudinally (paper Fig. 4a):
# LiDAR and camera at the front looking along the vehicle's x axis, MTi-680G-class IMU with its x
# axis along the vehicle, wheel odometer on an axle, GNSS antenna on the roof.
# Every key is required (no defaults). Frames: V = vehicle (origin on the rail-level track
# centreline, x front, y left, z up), B = IMU, O = odometer (x along the track, the vehicle's
# front), L = LiDAR, C = camera (x right, y down, z forward). T_a_b maps b into a; rpy_deg is
# roll, pitch, yaw in degrees with R = Rz(yaw) Ry(pitch) Rx(roll).
name: sim-hq-longitudinal-dense
gravity_mps2: 9.80665            # magnitude of g^W used for the specific force
mounting:
  T_v_b: {translation_m: [3.0, 0.0, 1.6], rpy_deg: [0.0, 0.0, 0.0]}     # IMU in the vehicle
  T_b_o: {translation_m: [-5.0, 0.0, -1.15], rpy_deg: [0.0, 0.0, 0.0]}  # odometer axle in B
  p_b_ant_m: [0.0, 0.0, 2.2]                                            # antenna in B
  T_b_l: {translation_m: [0.4, 0.0, 0.1], rpy_deg: [0.0, 0.0, 0.0]}     # LiDAR in B (part 2)
  T_b_c: {translation_m: [0.4, 0.1, 0.1], rpy_deg: [-90.0, 0.0, -90.0]} # camera in B (part 2)
imu:
  rate_hz: 400
  # MTi-680G class. White noise densities from the data sheet.
  gyro_noise_density_deg_s_rthz: 0.007
  accel_noise_density_ug_rthz: 60
  # Bias random walks chosen so that over a ~20 min run the bias wanders by about its bias
  # instability (8 deg/h, 15 ug): rw = instability / sqrt(1200 s).
  gyro_bias_random_walk_deg_h_rts: 0.25
  accel_bias_random_walk_ug_rts: 0.45
  # Spread of the turn-on biases (drawn once per run, per axis).
  gyro_bias_initial_sigma_deg_h: 20
  accel_bias_initial_sigma_ug: 100
odometer:
  rate_hz: 100                   # must divide the IMU rate (all sensors tick on the IMU clock)
  speed_noise_mps: 0.02          # white, per sample
  quantization_mps: 0.01         # output resolution
  scale_mean: 1.02               # c in paper eq. 6 (c * measured = true): wheel worn 2 %
  scale_sigma: 0.005             # Gauss-Markov drift of c around the mean
  scale_correlation_time_s: 600
  slip:                          # slip (traction) / slide (braking) bursts, by season
    summer: {traction_bursts_per_min: 0.2, braking_bursts_per_min: 0.3, min_accel_mps2: 0.05,
             duration_min_s: 0.5, duration_max_s: 2.0, slip_min: 0.03, slip_max: 0.10,
             slide_min: 0.05, slide_max: 0.20}
    winter: {traction_bursts_per_min: 3.0, braking_bursts_per_min: 4.0, min_accel_mps2: 0.05,
             duration_min_s: 0.5, duration_max_s: 4.0, slip_min: 0.05, slip_max: 0.30,
             slide_min: 0.10, slide_max: 0.50}
gnss:
  rate_hz: 2                     # single-point positioning; must divide the IMU rate
  horizontal_sigma_m: 1.5        # per axis (about 2 m horizontal radial)
  vertical_sigma_m: 3.0          # twice the horizontal
  correlation_time_s: 60         # first-order Gauss-Markov
  reported_sigma_scale: 1.0      # reported sigma = this * true sigma, outside optimistic episodes
  optimistic: {episodes_per_min: 0.5, duration_s: 30, factor: 0.25}   # receiver over-confident
  outliers: {probability: 0.01, min_m: 10, max_m: 50}                 # multipath, per fix
  portal: {zone_m: 300, sigma_factor: 3.0, outlier_probability: 0.1}  # near tunnel portals
lidar:                           # Livox-Horizon-like (issue 5)
  rate_hz: 10                    # frames of 0.1 s; must divide the IMU rate
  points_per_second: 480000      # point slots (returns + misses)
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
