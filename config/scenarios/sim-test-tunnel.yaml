# Keys, units and ranges: see sim-test-straight.yaml (every key is required).
# sim-test-tunnel: 30 s at 100 km/h on a high-speed line through a 300 m tunnel (no GNSS inside,
# degraded near the portals), lateral rig, night, winter.
name: sim-test-tunnel
seed: 14
origin: {lat_deg: 31.2, lon_deg: 121.4, height_m: 10.0}
rig: ../rigs/sim-ch-lateral.yaml
conditions: {time_of_day: night, season: winter}
line:
  start: {east_m: 0.0, north_m: 0.0, up_m: 0.0, heading_deg: -20.0}
  gauge_m: 1.435
  rail_head_distance_m: 1.5
  horizontal:
    - straight: {length_m: 200}
    - curve: {radius_m: 5500, direction: left, length_m: 300, cant_mm: 130, transition_in_m: 150, transition_out_m: 150}
    - straight: {length_m: 200}
  vertical:
    start_grade_permille: 0.0
    changes:
      - {at_m: 400, grade_permille: -12.0, curve_length_m: 300}
  stations: []
  tunnels:
    - {name: Hill, from_m: 300, to_m: 600}
  bridges: []
  irregularity: {vertical_rms_mm: 0.8, lateral_rms_mm: 0.8, cross_level_rms_mm: 0.5, wavelength_min_m: 10,
                 wavelength_max_m: 120, components: 4}
  rail_joints: {enabled: false, spacing_m: 25, dip_mm: 0.0, width_m: 0.3}  # continuous welded rail
suspension: {bounce_mm: 3, sway_mm: 2, roll_mrad: 1.0, pitch_mrad: 0.5, wavelength_m: 25, bogie_spacing_m: 12}
run:
  direction: forward
  start_m: 10
  start_speed_kmh: 100
  phases:
    - cruise: {duration_s: 30}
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
