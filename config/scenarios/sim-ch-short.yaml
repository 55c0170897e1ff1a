# Keys, units and ranges: see sim-test-straight.yaml (every key is required).
# sim-ch-short: mirrors CH-Short of Table II (336 s, 2.4 km): high-speed line, midnight, winter,
# lateral rig; the run STARTS INSIDE A LARGE CURVE WITH FULL CANT (150 mm on R 5500 m, so the
# standing vehicle is rolled by ~5.7 deg: the gravity-initialisation case of the paper).
name: sim-ch-short
seed: 2202
origin: {lat_deg: 31.38, lon_deg: 120.95, height_m: 6.0}
rig: ../rigs/sim-ch-lateral.yaml
conditions: {time_of_day: night, season: winter}
line:
  start: {east_m: 0.0, north_m: 0.0, up_m: 0.0, heading_deg: 60.0}
  gauge_m: 1.435
  rail_head_distance_m: 1.5
  horizontal:
    - curve: {radius_m: 5500, direction: left, length_m: 1200, cant_mm: 150, transition_in_m: 0, transition_out_m: 500}
    - straight: {length_m: 1000}
  vertical:
    start_grade_permille: 3.0
    changes:
      - {at_m: 1400, grade_permille: -2.0, curve_length_m: 200}
  stations:
    - {name: Start, at_m: 10}
    - {name: End, at_m: 2410}
  tunnels: []
  bridges: []
  irregularity: {vertical_rms_mm: 0.8, lateral_rms_mm: 0.8, cross_level_rms_mm: 0.5, wavelength_min_m: 10,
                 wavelength_max_m: 120, components: 4}
  rail_joints: {enabled: false, spacing_m: 25, dip_mm: 0.0, width_m: 0.3}  # continuous welded rail
suspension: {bounce_mm: 3, sway_mm: 2, roll_mrad: 1.0, pitch_mrad: 0.5, wavelength_m: 25, bogie_spacing_m: 12}
run:
  direction: forward
  start_m: 10
  start_speed_kmh: 0
  phases:
    - dwell: {duration_s: 15}
    - change_speed: {to_kmh: 33, rate_mps2: 0.3}
    - stop_at: {station: End, rate_mps2: 0.4}
    - dwell: {duration_s: 15}
scene:                            # 3-D scene along the line (issue 5)
  line_class: high_speed          # high_speed | general
  sleeper_spacing_m: 0.6
  mast_spacing_m: 50
  contact_wire_height_m: 5.3
  tunnel: {clear_area_m2: 90, bracket_spacing_m: 1.5, lamp_spacing_m: 25}
  stations: {half_length_m: 225, platform_height_m: 1.25, platform_offset_m: 1.75, turnout_offset_m: 300}
  clutter: {town_radius_m: 800, town_per_100m: 5, country_per_100m: 0.8, min_offset_m: 6, max_offset_m: 60}
streams:                          # clock offset (stamp minus true time) and dropouts per stream
  imu: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  odometer: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  gnss: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  lidar: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  camera: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
