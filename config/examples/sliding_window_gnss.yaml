# Estimator settings of examples/sliding_window_gnss (the `make demo` job until OLIS lands):
# relative-pose factors between consecutive poses and GNSS fixes with lever arm in a sliding
# window. Schema: graph/include/raillomer/graph/estimator_config.h (every key required).
window:
  size: 10                         # keyframes
  first_estimate_jacobians: false

solver:
  linear_solver: DENSE_SCHUR
  max_iterations: 10               # LM iterations per window update
  max_time_s: 0.05                 # s
  threads: 1                       # the window is small; one thread avoids scheduling noise

factors:
  gnss_position:
    enabled: true
    noise: {type: diagonal, sigmas: [1.5, 1.5, 3.0]}   # m; the simulated fixes' true spread
    robust: {type: huber, scale: 3.0}                  # beyond 3 sigma weight falls off linearly
    params:
      lever_arm_m: [0.0, 0.5, 2.0]                     # antenna in B, m
  between_pose:
    enabled: true
    # The simulated relative-pose noise: 2 cm per axis, 0.05 deg (8.7e-4 rad) per axis.
    noise: {type: diagonal, sigmas: [0.02, 0.02, 0.02, 0.00087, 0.00087, 0.00087]}
    robust: {type: none}
