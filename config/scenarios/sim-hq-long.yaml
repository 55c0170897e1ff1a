# Keys, units and ranges: see sim-test-straight.yaml (every key is required).
# sim-hq-long: mirrors HQ-Long of the paper's Table II (1325 s, 25.2 km): general-speed line
# (curves 450-1500 m, cant up to 120 mm, grades up to 10 per mille, jointed rail), daytime,
# summer, longitudinal rig, BACKWARD motion throughout; one slow zone over the river bridge.
name: sim-hq-long
seed: 2101
origin: {lat_deg: 30.58, lon_deg: 114.27, height_m: 30.0}
rig: ../rigs/sim-hq-longitudinal.yaml
conditions: {time_of_day: day, season: summer}
line:
  start: {east_m: 0.0, north_m: 0.0, up_m: 0.0, heading_deg: 20.0}
  gauge_m: 1.435
  rail_head_distance_m: 1.5
  horizontal:
    - straight: {length_m: 1200}
    - curve: {radius_m: 800, direction: left, length_m: 600, cant_mm: 90, transition_in_m: 80, transition_out_m: 80}
    - straight: {length_m: 2500}
    - curve: {radius_m: 1200, direction: right, length_m: 900, cant_mm: 70, transition_in_m: 70, transition_out_m: 70}
    - straight: {length_m: 1800}
    - curve: {radius_m: 600, direction: left, length_m: 500, cant_mm: 110, transition_in_m: 100, transition_out_m: 100}
    - straight: {length_m: 3000}
    - curve: {radius_m: 1500, direction: right, length_m: 1200, cant_mm: 60, transition_in_m: 60, transition_out_m: 60}
    - straight: {length_m: 2200}
    - curve: {radius_m: 450, direction: left, length_m: 400, cant_mm: 120, transition_in_m: 110, transition_out_m: 110}
    - straight: {length_m: 1500}
    - curve: {radius_m: 1000, direction: right, length_m: 800, cant_mm: 80, transition_in_m: 80, transition_out_m: 80}
    - straight: {length_m: 3500}
    - curve: {radius_m: 700, direction: left, length_m: 700, cant_mm: 100, transition_in_m: 90, transition_out_m: 90}
    - straight: {length_m: 3500}
  vertical:
    start_grade_permille: 0.0
    changes:
      - {at_m: 2000, grade_permille: 6.0, curve_length_m: 300}
      - {at_m: 5000, grade_permille: -4.0, curve_length_m: 400}
      - {at_m: 9000, grade_permille: 10.0, curve_length_m: 400}
      - {at_m: 12000, grade_permille: 0.0, curve_length_m: 300}
      - {at_m: 16000, grade_permille: -8.0, curve_length_m: 400}
      - {at_m: 20000, grade_permille: 3.0, curve_length_m: 300}
      - {at_m: 24000, grade_permille: 0.0, curve_length_m: 300}
  stations:
    - {name: Xiaogan, at_m: 50}
    - {name: Hanchuan, at_m: 25250}
  tunnels: []
  bridges:
    - {name: Han river bridge, from_m: 7400, to_m: 7900}
  irregularity: {vertical_rms_mm: 1.5, lateral_rms_mm: 1.5, cross_level_rms_mm: 1.0, wavelength_min_m: 5,
                 wavelength_max_m: 50, components: 4}
  rail_joints: {enabled: true, spacing_m: 25, dip_mm: 1.0, width_m: 0.3}   # jointed rail
suspension: {bounce_mm: 4, sway_mm: 3, roll_mrad: 1.5, pitch_mrad: 0.8, wavelength_m: 18, bogie_spacing_m: 9}
run:
  direction: backward
  start_m: 50
  start_speed_kmh: 0
  phases:
    - dwell: {duration_s: 10}
    - change_speed: {to_kmh: 76, rate_mps2: 0.4}
    - cruise: {distance_m: 6000}
    - change_speed: {to_kmh: 45, rate_mps2: 0.5}    # slow zone over the bridge
    - cruise: {distance_m: 900}
    - change_speed: {to_kmh: 76, rate_mps2: 0.4}
    - stop_at: {station: Hanchuan, rate_mps2: 0.6}
    - dwell: {duration_s: 10}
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
