# Keys, units and ranges: see sim-test-straight.yaml (every key is required).
# sim-ch-tunnel: mirrors CH-Tunnel of Table II (475 s, 4.2 km): high-speed line at midnight in
# winter, lateral rig, THREE CONSECUTIVE TUNNELS (0.7, 1.7 and 0.9 km; no GNSS inside, degraded
# near the portals).
name: sim-ch-tunnel
seed: 2203
origin: {lat_deg: 29.71, lon_deg: 118.32, height_m: 140.0}
rig: ../rigs/sim-ch-lateral.yaml
conditions: {time_of_day: night, season: winter}
line:
  start: {east_m: 0.0, north_m: 0.0, up_m: 0.0, heading_deg: 200.0}
  gauge_m: 1.435
  rail_head_distance_m: 1.5
  horizontal:
    - straight: {length_m: 1000}
    - curve: {radius_m: 6000, direction: right, length_m: 1500, cant_mm: 110, transition_in_m: 450, transition_out_m: 450}
    - straight: {length_m: 1100}
  vertical:
    start_grade_permille: 8.0
    changes:
      - {at_m: 1200, grade_permille: 12.0, curve_length_m: 200}
      - {at_m: 3200, grade_permille: -5.0, curve_length_m: 400}
  stations:
    - {name: Portal station, at_m: 50}
    - {name: Valley siding, at_m: 4250}
  tunnels:
    - {name: Tunnel 1, from_m: 300, to_m: 1000}
    - {name: Tunnel 2, from_m: 1150, to_m: 2850}
    - {name: Tunnel 3, from_m: 3000, to_m: 3900}
  bridges:
    - {name: gorge bridge, from_m: 1010, to_m: 1140}
  irregularity: {vertical_rms_mm: 0.8, lateral_rms_mm: 0.8, cross_level_rms_mm: 0.5, wavelength_min_m: 10,
                 wavelength_max_m: 120, components: 4}
  rail_joints: {enabled: false, spacing_m: 25, dip_mm: 0.0, width_m: 0.3}  # continuous welded rail
suspension: {bounce_mm: 3, sway_mm: 2, roll_mrad: 1.0, pitch_mrad: 0.5, wavelength_m: 25, bogie_spacing_m: 12}
run:
  direction: forward
  start_m: 50
  start_speed_kmh: 0
  phases:
    - dwell: {duration_s: 10}
    - change_speed: {to_kmh: 37, rate_mps2: 0.3}
    - stop_at: {station: Valley siding, rate_mps2: 0.4}
    - dwell: {duration_s: 10}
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
