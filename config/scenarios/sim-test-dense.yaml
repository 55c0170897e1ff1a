# Simulator scenario (reference for all keys; every key is required, nothing is defaulted).
# sim-test-dense: sim-test-straight (same line, seed and events) seen by a LiDAR of 480,000
# slots/s (rigs/sim-hq-longitudinal-dense.yaml): the 24k-points-per-frame speed case of OLIS.
# sim-test-straight: 30 s test run on a straight, jointed general-speed line with a gentle grade
# change: start from rest, accelerate, cruise, brake to a stop at a station, dwell.
#
# Units are in the key names. Chainage s is the horizontal arc length along the line from its
# start (m). Headings are measured from east, counter-clockwise (deg).
name: sim-test-dense
seed: 11                          # all noise, irregularities and events derive from it
origin: {lat_deg: 30.52, lon_deg: 114.31, height_m: 25.0}   # WGS84 origin of the local ENU frame W
rig: ../rigs/sim-hq-longitudinal-dense.yaml   # sensor rig file, relative to this file
conditions:
  time_of_day: day                # day | night (used by the camera of part 2)
  season: summer                  # summer | winter (winter: wet rails, frequent wheel slip)
line:
  start: {east_m: 0.0, north_m: 0.0, up_m: 0.0, heading_deg: 30.0}  # top of rail at chainage 0
  gauge_m: 1.435
  rail_head_distance_m: 1.5       # between rail-head centre lines; cant roll = asin(cant / this)
  horizontal:                     # elements in order from chainage 0
    - straight: {length_m: 1000}
    # a curve element: {radius_m (>= 150), direction: left|right, length_m (circular arc),
    #   cant_mm (0..200), transition_in_m, transition_out_m (clothoids, curvature and cant
    #   ramped linearly from/to zero; 0 = none)}
  vertical:
    start_grade_permille: 0.0     # -40..40 (rise per horizontal km, in m)
    changes:                      # grade changes at points of vertical intersection, joined by
      - {at_m: 200, grade_permille: 4.0, curve_length_m: 150}   # parabolic vertical curves
  stations:
    - {name: Start, at_m: 20}
    - {name: Halt, at_m: 128}
  tunnels: []                     # each {name, from_m, to_m}: no GNSS inside
  bridges: []                     # each {name, from_m, to_m}
  irregularity:                   # smooth seeded track irregularities (sums of sinusoids)
    vertical_rms_mm: 1.5
    lateral_rms_mm: 1.5
    cross_level_rms_mm: 1.0
    wavelength_min_m: 5
    wavelength_max_m: 50
    components: 4                 # sinusoids per channel
  rail_joints: {enabled: true, spacing_m: 25, dip_mm: 1.0, width_m: 0.3}  # jointed rail (jolts)
suspension:                       # body motion on its springs, excited along the track
  bounce_mm: 4
  sway_mm: 3
  roll_mrad: 1.5
  pitch_mrad: 0.8
  wavelength_m: 18
  bogie_spacing_m: 9              # car body pitch/roll = chord grade / mean cant between bogies
run:
  direction: forward              # forward | backward (body x against the motion, odometer < 0)
  start_m: 20                     # chainage at t = 0
  start_speed_kmh: 0
  phases:                         # change_speed {to_kmh, rate_mps2} | cruise {distance_m | duration_s}
    - dwell: {duration_s: 2}      #   | dwell {duration_s} | stop_at {station | at_m, rate_mps2}
    - change_speed: {to_kmh: 30, rate_mps2: 1.0}
    - stop_at: {station: Halt, rate_mps2: 1.2}   # cruises, then brakes to stop here
    - dwell: {duration_s: 3}
scene:                            # 3-D scene along the line (issue 5)
  line_class: general             # high_speed | general
  sleeper_spacing_m: 0.6
  mast_spacing_m: 50
  contact_wire_height_m: 5.8
  tunnel: {clear_area_m2: 45, bracket_spacing_m: 1.5, lamp_spacing_m: 25}
  stations: {half_length_m: 150, platform_height_m: 0.76, platform_offset_m: 1.75, turnout_offset_m: 200}
  clutter: {town_radius_m: 800, town_per_100m: 7, country_per_100m: 1.5, min_offset_m: 6, max_offset_m: 60}
streams:                          # per stream: clock offset (stamp minus true time) and dropouts
  imu: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  odometer: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  gnss: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  lidar: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
  camera: {clock_offset_s: 0.0, dropout: {intervals_s: [], rate_per_s: 0.0, mean_length_s: 0.0}}
