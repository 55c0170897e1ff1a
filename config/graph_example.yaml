# Estimator configuration example (graph core): which factor families are in the sliding-window
# graph, how each is weighted (noise model) and robustified (robust kernel), their parameters,
# the window size and the solver options. Read by raillomer::loadEstimatorConfig
# (graph/include/raillomer/graph/estimator_config.h) against the registry filled by
# raillomer::factors::registerAll. Every key is required unless noted; an unknown family or key,
# a missing key, a wrong type or an out-of-range value stops with an error naming this file, the
# line, the key path and what was expected. Nothing falls back to a default.
#
# Scalars are strict: numbers unquoted, integers without a fraction, booleans true/false only.
# Ablations ("w/o GNSS", ...) are copies of this file with families switched off.

window:
  size: 10                         # keyframes kept in the sliding window (integer >= 2)
  first_estimate_jacobians: false  # linearize marginalized states at their first estimate

solver:
  linear_solver: DENSE_SCHUR  # DENSE_QR | DENSE_NORMAL_CHOLESKY | DENSE_SCHUR |
                              # SPARSE_NORMAL_CHOLESKY | SPARSE_SCHUR | ITERATIVE_SCHUR
  max_iterations: 10          # Levenberg-Marquardt iterations per solve (>= 1)
  max_time_s: 0.05            # wall-clock cap per solve, s (> 0); 0.05 s keeps a 10 Hz LiDAR
                              # pipeline real-time with time left for the front end
  threads: 2                  # solver threads (>= 1); this machine class has 2 cores

# Factor families by registered name. A family that is not listed is disabled.
# noise: the residual's Gaussian model, in the residual's units; its size is the family's
#   residual dimension. {type: isotropic, sigma: s} | {type: diagonal, sigmas: [s1, ..., sn]} |
#   {type: covariance, matrix: [row-major n x n, symmetric positive definite]}.
# robust: {type: none} | {type: huber|cauchy|tukey, scale: c}, c in whitened units (sigmas).
# params: the family's own parameters (see factors/src/register_all.cc); may be left out when
#   the family has no required parameter.
factors:
  gnss_position:               # r = p_w_b + R_w_b p_b_ant - z_w, m (3)
    enabled: true
    # Single-point GNSS (the paper uses SPP, not RTK): about 1.5 m horizontal, 3 m vertical.
    noise: {type: diagonal, sigmas: [1.5, 1.5, 3.0]}
    # Huber at 2 sigma: fixes with multipath jumps get linear, not quadratic, weight.
    robust: {type: huber, scale: 2.0}
    params:
      lever_arm_m: [0.0, 0.0, 1.2]  # antenna phase centre in the IMU frame B, m (each in [-50, 50])

  between_pose:                # r = [R_m^T (p_ij - p_m), Log(R_m^T R_ij)], [m, rad] (6)
    enabled: false             # switched on by pipelines that add scan-matching constraints
    # [dp (m), dtheta (rad)]: 5 cm per position axis, 0.005 rad (0.3 deg) per rotation axis.
    noise: {type: diagonal, sigmas: [0.05, 0.05, 0.05, 0.005, 0.005, 0.005]}
    robust: {type: none}
