# Keys, units and ranges: see sim-test-straight.yaml (every key is required).
# sim-ch-long: mirrors CH-Long of Table II (715 s, 6.5 km): high-speed line (curves 5500-7000 m
# with long transitions, cant up to 140 mm, continuous welded rail, grades up to 12 per mille,
# a viaduct), at midnight in winter (wet rails: frequent wheel slip), lateral rig; the
# maintenance vehicle slows down through a work zone.
name: sim-ch-long
seed: 2201
origin: {lat_deg: 31.33, lon_deg: 120.62, height_m: 8.0}
rig: ../rigs/sim-ch-lateral.yaml
conditions: {time_of_day: night, season: winter}
line:
  start: {east_m: 0.0, north_m: 0.0, up_m: 0.0, heading_deg: 110.0}
  gauge_m: 1.435
  rail_head_distance_m: 1.5
  horizontal:
    - straight: {length_m: 1200}
    - curve: {radius_m: 7000, direction: left, length_m: 1400, cant_mm: 120, transition_in_m: 500, transition_out_m: 500}
    - straight: {length_m: 800}
    - curve: {radius_m: 5500, direction: right, length_m: 1000, cant_mm: 140, transition_in_m: 560, transition_out_m: 560}
    - straight: {length_m: 600}
  vertical:
    start_grade_permille: 0.0
    changes:
      - {at_m: 1500, grade_permille: 12.0, curve_length_m: 300}
      - {at_m: 4000, grade_permille: -6.0, curve_length_m: 450}
      - {at_m: 6000, grade_permille: 0.0, curve_length_m: 150}
  stations:
    - {name: Suzhou depot, at_m: 100}
    - {name: Kunshan siding, at_m: 6600}
  tunnels: []
  bridges:
    - {name: viaduct, from_m: 2000, to_m: 3500}
  irregularity: {vertical_rms_mm: 0.8, lateral_rms_mm: 0.8, cross_level_rms_mm: 0.5, wavelength_min_m: 10,
                 wavelength_max_m: 120, components: 4}
  rail_joints: {enabled: false, spacing_m: 25, dip_mm: 0.0, width_m: 0.3}  # continuous welded rail
suspension: {bounce_mm: 3, sway_mm: 2, roll_mrad: 1.0, pitch_mrad: 0.5, wavelength_m: 25, bogie_spacing_m: 12}
run:
  direction: forward
  start_m: 100
  start_speed_kmh: 0
  phases:
    - dwell: {duration_s: 20}
    - change_speed: {to_kmh: 40, rate_mps2: 0.3}
    - cruise: {distance_m: 2500}
    - change_speed: {to_kmh: 20, rate_mps2: 0.4}     # work zone
    - cruise: {duration_s: 60}
    - change_speed: {to_kmh: 40, rate_mps2: 0.3}
    - stop_at: {station: Kunshan siding, rate_mps2: 0.4}
    - dwell: {duration_s: 20}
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
