# Keys, units and ranges: see sim-test-straight.yaml (every key is required).
# sim-test-curve: 28 s at 50 km/h from a straight through a clothoid into a 400 m curve with
# 120 mm cant and out again, over a vertical curve; jointed rail. Used by the IMU consistency test.
name: sim-test-curve
seed: 12
origin: {lat_deg: 30.52, lon_deg: 114.31, height_m: 25.0}
rig: ../rigs/sim-hq-longitudinal.yaml
conditions: {time_of_day: day, season: summer}
line:
  start: {east_m: 100.0, north_m: -50.0, up_m: 2.0, heading_deg: 75.0}
  gauge_m: 1.435
  rail_head_distance_m: 1.5
  horizontal:
    - straight: {length_m: 100}
    - curve: {radius_m: 400, direction: left, length_m: 200, cant_mm: 120, transition_in_m: 80, transition_out_m: 80}
    - straight: {length_m: 500}
  vertical:
    start_grade_permille: -3.0
    changes:
      - {at_m: 250, grade_permille: 8.0, curve_length_m: 120}
  stations: []
  tunnels: []
  bridges:
    - {name: Creek, from_m: 330, to_m: 370}
  irregularity: {vertical_rms_mm: 1.5, lateral_rms_mm: 1.5, cross_level_rms_mm: 1.0, wavelength_min_m: 5,
                 wavelength_max_m: 50, components: 4}
  rail_joints: {enabled: true, spacing_m: 25, dip_mm: 1.0, width_m: 0.3}   # jointed rail
suspension: {bounce_mm: 4, sway_mm: 3, roll_mrad: 1.5, pitch_mrad: 0.8, wavelength_m: 18, bogie_spacing_m: 9}
run:
  direction: forward
  start_m: 20
  start_speed_kmh: 50
  phases:
    - cruise: {duration_s: 28}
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
