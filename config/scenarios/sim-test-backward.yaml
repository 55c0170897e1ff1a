# Keys, units and ranges: see sim-test-straight.yaml (every key is required).
# sim-test-backward: 30 s backward run (the body x axis points against the motion, as in HQ-Long):
# start from rest, accelerate to 40 km/h into a right-hand curve, cruise.
name: sim-test-backward
seed: 13
origin: {lat_deg: 30.52, lon_deg: 114.31, height_m: 25.0}
rig: ../rigs/sim-hq-longitudinal.yaml
conditions: {time_of_day: day, season: summer}
line:
  start: {east_m: 0.0, north_m: 0.0, up_m: 0.0, heading_deg: 180.0}
  gauge_m: 1.435
  rail_head_distance_m: 1.5
  horizontal:
    - straight: {length_m: 60}
    - curve: {radius_m: 500, direction: right, length_m: 150, cant_mm: 100, transition_in_m: 60, transition_out_m: 60}
    - straight: {length_m: 300}
  vertical:
    start_grade_permille: 5.0
    changes: []
  stations: []
  tunnels: []
  bridges: []
  irregularity: {vertical_rms_mm: 1.5, lateral_rms_mm: 1.5, cross_level_rms_mm: 1.0, wavelength_min_m: 5,
                 wavelength_max_m: 50, components: 4}
  rail_joints: {enabled: true, spacing_m: 25, dip_mm: 1.0, width_m: 0.3}   # jointed rail
suspension: {bounce_mm: 4, sway_mm: 3, roll_mrad: 1.5, pitch_mrad: 0.8, wavelength_m: 18, bogie_spacing_m: 9}
run:
  direction: backward
  start_m: 10
  start_speed_kmh: 0
  phases:
    - dwell: {duration_s: 2}
    - change_speed: {to_kmh: 40, rate_mps2: 0.8}
    - cruise: {duration_s: 6.0}
scene:                            # 3-D scene along the line (issue 5)
  line_class: general             # high_speed | general
  sleeper_spacing_m: 0.6
  mast_spacing_m: 50
  contact_wire_height_m: 5.8
  tunnel: {clear_area_m2: 45, bracket_spacing_m: 1.5, lamp_spacing_m: 25}
  stations: {half_length_m: 150, platform_height_m: 0.76, platform_offset_m: 1.75, turnout_offset_m: 200}
  clutter: {town_radius_m: 800, town_per_100m: 7, country_per_100m: 1.5, min_offset_m: 6, max_offset_m: 60}
streams:                          # clock offset (stamp minus true time) and dropouts per stream
  imu: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  odometer: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  gnss: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  lidar: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  camera: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
