# Keys, units and ranges: see sim-test-straight.yaml (every key is required).
# sim-hq-short: mirrors HQ-Short of Table II (423 s, 6.3 km): general-speed line, daytime,
# summer, longitudinal rig, forward motion, from station to station.
name: sim-hq-short
seed: 2102
origin: {lat_deg: 30.61, lon_deg: 114.12, height_m: 28.0}
rig: ../rigs/sim-hq-longitudinal.yaml
conditions: {time_of_day: day, season: summer}
line:
  start: {east_m: 0.0, north_m: 0.0, up_m: 0.0, heading_deg: -35.0}
  gauge_m: 1.435
  rail_head_distance_m: 1.5
  horizontal:
    - straight: {length_m: 800}
    - curve: {radius_m: 500, direction: right, length_m: 400, cant_mm: 110, transition_in_m: 90, transition_out_m: 90}
    - straight: {length_m: 1500}
    - curve: {radius_m: 900, direction: left, length_m: 600, cant_mm: 80, transition_in_m: 70, transition_out_m: 70}
    - straight: {length_m: 1200}
    - curve: {radius_m: 350, direction: right, length_m: 300, cant_mm: 120, transition_in_m: 100, transition_out_m: 100}
    - straight: {length_m: 1500}
  vertical:
    start_grade_permille: 2.0
    changes:
      - {at_m: 1500, grade_permille: -6.0, curve_length_m: 300}
      - {at_m: 3500, grade_permille: 12.0, curve_length_m: 400}
      - {at_m: 5200, grade_permille: 0.0, curve_length_m: 300}
  stations:
    - {name: Tianmen, at_m: 100}
    - {name: Yuekou, at_m: 6400}
  tunnels: []
  bridges:
    - {name: canal bridge, from_m: 2900, to_m: 3050}
  irregularity: {vertical_rms_mm: 1.5, lateral_rms_mm: 1.5, cross_level_rms_mm: 1.0, wavelength_min_m: 5,
                 wavelength_max_m: 50, components: 4}
  rail_joints: {enabled: true, spacing_m: 25, dip_mm: 1.0, width_m: 0.3}   # jointed rail
suspension: {bounce_mm: 4, sway_mm: 3, roll_mrad: 1.5, pitch_mrad: 0.8, wavelength_m: 18, bogie_spacing_m: 9}
run:
  direction: forward
  start_m: 100
  start_speed_kmh: 0
  phases:
    - change_speed: {to_kmh: 60, rate_mps2: 0.5}
    - stop_at: {station: Yuekou, rate_mps2: 0.6}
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
