# OLIS without the odometer (ablation). OLIS: the LiDAR-inertial-odometer subsystem of RailLoMer-V (paper Sec. III-IV), with the rail
# plane factor and the odometer scale state. `raillomer run --config config/olis.yaml ...`.
# Strict: every key is required and unknown keys are errors (file, line and key are named).
# Sensor models (IMU densities, odometer noise and mounting, LiDAR extrinsic, gravity) come from
# the data's calibration; this file holds the estimator's settings. Ablations:
# olis_no_rail.yaml (use_rail_plane: false), olis_no_odom.yaml (use_odometer: false).
name: olis_no_odom
use_odometer: false              # ablation: OLIS without the odometer (IMU-only preintegration, no c)
use_rail_plane: true             # rail-track plane factor (eq. 13-15) to a frame up to rail.plane_baseline_states back
progress_interval_s: 30          # a progress line every 30 s of data (0: none)

window:
  states: 8                      # N_K (eq. 4): one state per LiDAR frame (0.1 s) -> 0.8 s of window
  solver:
    linear_solver: DENSE_SCHUR   # ~8 x 16 tangent dims, no landmarks: dense is fastest
    max_iterations: 4            # the new state starts at the registered pose: a few LM steps suffice
    max_solve_time_s: 1.0        # safety cap only: max_iterations bounds the solve; a tight wall-clock
                                 # cap (0.03 s) made results depend on the machine load (sim-ch-short:
                                 # ATE 0.078 % and 0.156 % for the same configuration and seed)
    threads: 1                   # ~130 tangent dims, ~900 residual blocks: waking a second thread per
                                 # evaluation costs more than it saves (optimization 4.4 -> 2.5 ms/scan)

imu_odometer:
  imu_noise_scale: 2.0           # x calibration densities: vibration of the car body on jointed rail
  odom_speed_noise_scale: 2.0    # x calibration (sigma / sqrt(rate)): quantization, wheel vibration
  odom_lateral_noise_density_mps_rthz: 0.02   # non-holonomic slack: sway of the body on its springs
  odom_vertical_noise_density_mps_rthz: 0.0063  # bounce: ~2 mm RMS of vertical travel per 0.1 s frame (4 mm at
                                 # 18 m, 21 m/s) = 2 mm / sqrt(0.1 s); 0.02 let the climb follow the LiDAR (RESULTS)
  odom_scale_random_walk_floor_rts: 1.0e-4    # scale c drift when the calibration states none
  nonholonomic_at_track_origin: true  # no-side-slip constraints at the car body's reference point
                                 # between the bogies (origin of the track frame), not at the axle:
                                 # an axle off that point slides sideways in the body in curves
  wheel_slip:                    # odometer vs accelerometer (pipeline/wheel_slip.h); winter slip bursts
    enabled: true                # of 5-30 % for 0.5-4 s otherwise bend velocity, scale and gyro bias
    horizon_s: 1.0               # anchor trails the newest sample by 1 s while the wheel rolls
    speed_average_s: 0.2         # 10 odometer samples at 50 Hz at each end: 0.02 -> 0.0065 m/s
    threshold_mps: 0.08          # 0.02 m/s^2 accel error x 1 s + 6.5 sigma of the two averaged
                                 # ends (0.009 m/s); a 5 % slip is caught from ~2 m/s on
    release_mps: 0.04            # end of the episode when |d| < 0.04 m/s + accel_error x span
    accel_error_mps2: 0.02       # along-track accel error: bias 1 mg + 0.1 deg of attitude
    release_hold_s: 0.3
    max_hold_s: 8.0              # 2x the longest burst; the accel error over 8 s ~0.15 m/s
    speed_noise_density_mps_rthz: 1.0   # in slip frames: the forward speed carries ~nothing

init:
  duration_s: 2.0                # IMU + odometer span for gravity: the body bounce/sway velocity
                                 # (~2 cm/s) at the two ends enters as dv / duration
  speed_average_s: 0.1           # odometer speed averaged at each end (10 samples at 100 Hz)
  stationary_speed_mps: 0.05     # below this all along: standing, gyro bias = mean gyro
  prior_sigma:
    position_m: 0.001            # gauge: W's origin is the first state
    yaw_deg: 0.01                # gauge: W's heading is the first state's
    tilt_deg: 0.3                # gravity direction from 1 s of data (bias 100 ug ~ 0.006 deg; margin)
    velocity_mps: 0.1            # from the averaged odometer speed
    velocity_no_odometer_mps: 2.0  # static / low-dynamics assumption without odometer
    accel_bias_mps2: 0.002       # 2x the MTi-class turn-on spread (100 ug): b_a trades with tilt
                                 # (0.01 m/s^2 = 0.06 deg), so a loose prior lets the start tilt the map
    gyro_bias_radps: 0.0005      # ~100 deg/h: MTi-class turn-on spread (20 deg/h) with margin
    odom_scale: 0.05             # wheel wear / diameter: a few percent

keyframes:
  min_translation_m: 2.0         # new map keyframe after 2 m of travel ... (1 m: the heading followed the z
                                 # gyro bias, sim-ch-long 0.22 %; RESULTS, "Corridors")
  min_rotation_deg: 2.0          # ... or 2 deg of turn since the last one
  rest_interval_s: 0.0           # standing: a frame every N s joins the map at the last keyframe's pose; off:
                                 # 0.5 fixed the start's registrations but sent sim-hq-long off (RESULTS, OLIS)
  dense_min_translation_m: 1.0   # after 1 m in a corridor frame (lidar.along_track_corridor_ratio; 2 m cost the
                                 # tunnels) and while the local map fills (the start); 0 = min_translation_m

map:
  local_map:
    max_keyframes: 15            # features of the last 15 keyframes (~15 m of track) for matching
    index: rebuilt_tree          # fastest queries (lidar/local_map.h, benchmark)
    leaf_max_size: 10            # nanoflann leaf size
  output_leaf_m: 0.2             # voxel of the output PCD map
  flush_distance_m: 300          # voxels > 300 m behind the newest keyframe go to disk (bounded memory)
  point_stride: 1                # every deskewed point of a keyframe enters the voxel map
  write_in_background: true      # voxelise and spool the map on a worker thread (the same map)

lidar:
  threads: 2                     # the front end's pool (this machine has 2 cores): deskew, feature passes,
                                 # correspondence search in pieces, the rail extraction beside the features;
                                 # the same output with 1 (docs/olis.md)
  preprocess:
    min_range_m: 1.0             # paper IV-B: near returns have large axial range error
    max_range_m: 200.0           # beyond, few returns and large footprint
    intensity_filter: false
    min_intensity: 0
    max_intensity: 255
  deskew:
    max_extrapolation_s: 0.02    # 8 IMU periods at 400 Hz of slack at the frame ends
    rotation_only: false         # full 6-DoF deskew (3 m of travel per frame at 30 m/s)
  features:
    method: sequence             # scan order per emitter line plays LOAM's ring (10x faster than spatial)
    min_half_span_m: 0.3          # curvature neighbourhood half span (lidar/features.h)
    min_half_window: 3
    max_half_window: 15
    interleaved_lines: 6         # lasers fired in turn (Horizon, simulator)
    slot_rate_hz: 240000         # point slot from its time (missed slots are dropped); used only when the
                                 # data's calibration.yaml does not state lidar.slot_rate_hz (the sensor's)
    max_slot_gap: 1
    max_neighbour_angle_deg: 1.0
    range_jump_ratio: 0.1
    grazing_spacing_ratio: 5.0
    depth_edges_are_edges: false       # the near side of a range jump is a silhouette that moves with the viewpoint: it pulls scan-to-map registration back towards the map (ratio 0.9857 -> 0.9952 of the true motion on sim-test-tunnel; docs/olis.md)
    thin_max_width_m: 0.5        # masts, poles, wires as edges on their axes (lidar/features.h); 0 = off
    edge_min_residual_m: 0.06
    plane_max_residual_m: 0.03
    spatial_neighbours: 20
    spatial_max_radius_m: 1.0
    region_azimuth_bins: 8
    region_elevation_bins: 3
    max_edges_per_region: 40
    max_planes_per_region: 200
    edge_leaf_m: 0.3
    plane_leaf_m: 0.6            # coarse: caps matching cost at 24k points per frame
  registration:
    correspondence:
      num_neighbors: 5           # paper: the 5 nearest points
      max_neighbor_distance_m: 1.0
      edge_min_eigen_ratio: 3.0
      edge_max_point_line_distance_m: 0.2
      edge_max_rms_distance_m: 0.05
      edge_point_spacing_m: 1.0
      plane_max_point_distance_m: 0.2
      plane_min_eigen_ratio: 3.0
      plane_max_rms_distance_m: 0.05
      plane_min_width_m: 0.05
      plane_min_incidence_deg: 8.0   # grazing ground (lidar/correspondence.h): from a sensor at 1.7-1.9 m
                                     # the ground beyond ~13 m; its apparent height moves with the
                                     # viewing distance (sim-ch-short 120 s: vertical error -1.21 /
                                     # -0.75 / -0.30 / +0.61 m at 0 / 4 / 8 / 12 deg)
      edge_sigma_m: 0.05         # 2 cm range noise + surface departure over 1 m
      plane_sigma_m: 0.05
      robust_kernel: huber
      robust_scale_m: 0.1
    max_outer_iterations: 6      # from the IMU/odometer prediction (cm off) few rounds are needed
    solver_iterations: 4
    converged_translation_m: 0.002
    converged_rotation_rad: 3.0e-5
    min_correspondences: 30
    threads: 1
    solver: dense_lm             # 6x6 Levenberg-Marquardt per outer iteration (ceres: the same via Ceres)
  window_factors: points         # points: edge/plane factors in the window (registration prior when
                                 # degenerate) | registration_prior: one pose prior per frame
  registration_information_scale: 0.1  # the registration's J^T J assumes independent points: scaled down
  max_correction_m: 0.3          # registration gate vs the IMU/odometer prediction. Over 0.1 s the prediction
                                 # is good to cm once the odometer scale has converged, but not before: a 5 %
                                 # scale error is 0.1 m per frame at 76 km/h, and a 0.1 m gate then locked the
                                 # LiDAR out for good (sim-hq-long diverged); 0.3 m admits the corrections
                                 # that fix it (0.1 / 0.2 / 0.3 m: RESULTS, OLIS)
  max_correction_deg: 0.5
  reacquire_after_frames: 0      # 0 = off; N > 0: after N gated frames in a row the rotation gate is
  reacquire_correction_deg: 0.5  # this until one is accepted (for a tight max_correction_deg; RESULTS)
  tilt_information_fraction: 1.0  # 1 = off; f < 1: the frame's edge/plane factors keep f of their tilt
                                 # information, a pose prior gives the rest back along translation + yaw
  vertical_information_fraction: 0  # 1 = off; g < 1: the frame's LiDAR factors keep g of their height and tilt
                                 # information (0: none, no factors), a pose prior gives the rest back along x, y
                                 # and yaw, and the state starts at the predicted height and tilt (olis_config.h)
  vertical_information_when: outside_tunnels  # always | receding | outside_corridors | outside_tunnels: in every
                                 # frame but a tunnel's corridor frames (along_track_corridor_ratio, lidar.tunnel):
                                 # with the thin edges open country climbs, the tunnels' walls hold the height, and
                                 # a platform's few corridor frames pitched sim-hq-long for good (olis_config.h)
  receding_min_speed_mps: 0.2    # receding: faster than this along -x of L (1.0 left the start's slow frames to the LiDAR)
  tunnel:                        # outside_tunnels (pipeline/tunnel_detector.h): a corridor frame is a tunnel's when
    window_m: 200                # corridor frames cover >= half of the last 200 m: a stretch shorter than 100 m
    min_corridor_fraction: 0.5   # never is (platforms: <= 78 m), a tunnel is in after ~110 m (100 m: RESULTS)
  grazing_fallback_incidence_deg: 4  # a failed registration is tried once more with planes down to 4 deg (0 = off):
                                 # open country's ground 13-26 m ahead (RESULTS: sim-hq-long 0.326 -> 0.191 %)
  along_track_corridor_ratio: 0.1  # 0 = off; r > 0: a frame whose LiDAR factors hold less than r times as much
                                 # translation information along the track as across it (a corridor: tunnel walls)
                                 # gives the window none of the along-track part (olis_config.h)
  max_edge_factors: 40           # LiDAR factors per frame kept in the window (evenly subsampled)
  max_plane_factors: 120
  consistency_weight:            # scatter-matched weight of the window's edge/plane factors (olis_config.h)
    mode: scalar                 # off | scalar | per_axis (RESULTS: scalar against off on 3 seeds)
    window_frames: 30            # running mean over this many accepted frames
    max_weight: 10.0             # variance weight clamp [1, max_weight]
  degeneracy:                    # lidar/degeneracy.h (Zhang et al. 2016), on the registration information
    min_relative_eigenvalue: 0.01  # < 1 % of the features' information faces the direction
    min_eigenvalue: 0            # absolute test off
    rotation_length_scale_m: 10  # rotation rows compared at a 10 m lever (typical feature range)

straight_track:                  # heading constraint along straights (pipeline/straight_track.h; not in the paper)
  enabled: true                  # each state on a recognised straight gets a HeadingFactor at the entry heading
                                 # (sim-hq-long 0.31 -> 0.05 %; RESULTS, "Corridors")
  window_m: 100                  # the gyro's heading spans <= max_span_rad over the last 100 m to enter / stay:
  max_span_rad: 0.002            # R = 7000 m turns 14 mrad per 100 m, a straight 1.2 mrad (noise + 18 deg/h
                                 # at 11 m/s); the true heading is <= 2 mrad off when a transition ends it
  short_window_m: 30             # and changes <= max_short_change_rad over the last 30 m
  max_short_change_rad: 0.0015
  min_speed_mps: 3.0             # no factor below (a stop keeps the straight)
  max_bias_change_radps: 1.0e-4  # ~20 deg/h: leave when the yaw bias moved more since the entry
  sigma_rad: 0.002               # yaw of the car body on a straight: lateral irregularity 0.8 mm rms over
                                 # 10-120 m (<= 0.5 mrad) and sway, with margin
  huber_scale: 3.0               # whitened residual beyond 3 sigma is down-weighted
  in_corridors: false            # no factor on a corridor frame (lidar.along_track_corridor_ratio): the walls
                                 # hold the heading (sim-ch-tunnel 0.104 -> 0.065 %; RESULTS, "Corridors")

rail:
  sigma_scale: 2.0               # x the detection's suggested sigma (suspension roll, irregularities)
  huber_scale: 3.0               # whitened residual beyond 3 sigma is down-weighted
  extract_in_parallel: true      # on the second core, beside the feature extraction (same result)
  rail_points: off               # rail-head points against a map of rail heads: off | vertical | line;
                                 # off: a wash over twins and seeds (helps sim-hq-long, hurts sim-ch-*; RESULTS, OLIS)
  rail_point_leaf_m: 0.5         # their voxel down-sampling (m)
  level_on_straights: false      # cross-level factor on recognised straights (olis_config.h)
  level_delay_states: 0          # given to the state this many back (< window.states)
  plane_baseline_states: 7       # eq. 15 pairs a frame with the one 7 back (1: consecutive, the paper's; RESULTS)
  plane_along_curve: true        # the partner's plane carried along the curve: held as one plane it is off by
                                 # dpsi * sin(cant), 2.7 mrad over 15 m of 450 m (factors/rail_plane.h; RESULTS)
  track_mountings:               # nominal T_track_l per rig (the simulator gives it directly)
    sim-hq-longitudinal: {translation_m: [3.4, 0.0, 1.7], rpy_deg: [0.0, 0.0, 0.0]}
    sim-hq-longitudinal-dense: {translation_m: [3.4, 0.0, 1.7], rpy_deg: [0.0, 0.0, 0.0]}
    sim-ch-lateral: {translation_m: [0.8, 1.2, 1.9], rpy_deg: [0.0, 0.0, 0.0]}
  extractor:                     # rail/rail_extractor.h (values and reasons there)
    rail_head_distance_m: 1.5
    rail_height_m: 0.176
    bed_x_min_m: 1.0
    bed_x_max_m: 45.0
    bed_half_width_m: 1.8
    bed_level_half_width_m: 1.3
    bed_z_min_m: -0.6
    bed_z_max_m: 0.6
    min_bed_points: 200
    slice_length_m: 0.5
    min_slice_bed_points: 6
    band_inner_m: 0.25
    band_outer_m: 1.25
    min_rail_height_m: 0.10
    max_rail_height_m: 0.26
    head_band_m: 0.04
    seed_length_m: 5.0
    min_seed_candidates: 8
    min_seed_span_m: 3.0
    line_inlier_m: 0.05
    min_sample_separation_m: 1.0
    max_line_yaw_rad: 0.26
    grow_distance_m: 0.07
    head_top_band_m: 0.025
    grow_step_m: 1.0
    max_grow_gap_m: 6.0
    max_line_length_m: 12.9
    trim_below_sigma: 1.5
    trim_iterations: 0
    ransac_iterations: 120
    plane_outward_margin_m: -1.0
    min_common_length_m: 3.0
    min_plane_rail_points: 8
    plane_inlier_m: 0.025
    min_rail_inliers: 15
    gauge_tolerance_m: 0.03
    max_line_angle_rad: 0.02
    max_plane_tilt_rad: 0.05
    max_height_error_m: 0.10
    max_plane_rms_m: 0.015
    min_plane_inlier_fraction: 0.8
    sigma_angle_floor_rad: 0.002
    sigma_offset_floor_m: 0.01
    seed: 1
