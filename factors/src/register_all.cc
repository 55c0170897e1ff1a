#include "raillomer/factors/register_all.h"

namespace raillomer::factors {
namespace {

// Bound on each lever-arm component, m. A rail car body is about 27 m long, so an antenna can
// sit at most ~15 m from an IMU on the same car; 50 m leaves room for unusual rigs while still
// catching a lever arm typed in millimetres (e.g. 1200 instead of 1.2).
constexpr double kMaxLeverArmComponent_m = 50.0;

FactorFamily gnssPosition() {
  FactorFamily f;
  f.name = "gnss_position";
  f.residual_dim = 3;
  f.description =
      "GNSS position with antenna lever arm at a keyframe: r = p_w_b + R_w_b p_b_ant - z_w (paper Sec. "
      "III-D, GNSS eq. 16, with the fix at the keyframe time); residual in m, W = local ENU";
  ParamSpec lever;
  lever.name = "lever_arm_m";
  lever.size = 3;
  lever.min = -kMaxLeverArmComponent_m;
  lever.max = kMaxLeverArmComponent_m;
  lever.required = true;
  lever.unit = "m";
  lever.description = "antenna phase centre p_b_ant in the IMU body frame B";
  f.params.push_back(lever);
  return f;
}

FactorFamily betweenPose() {
  FactorFamily f;
  f.name = "between_pose";
  f.residual_dim = 6;
  f.description =
      "relative pose T_i_j (scan matching, odometry): r = [R_m^T (p_ij - p_m), Log(R_m^T R_ij)], tangent order "
      "[dp (m), dtheta (rad)]";
  return f;
}

FactorFamily family(const char* name, int dim, const char* description) {
  FactorFamily f;
  f.name = name;
  f.residual_dim = dim;
  f.description = description;
  return f;
}

FactorFamily preintegration(const char* name, int dim, const char* description, bool odometer) {
  FactorFamily f = family(name, dim, description);
  f.noise_from_measurement = true;  // whitened by the propagated covariance of the deltas
  auto density = [&](const char* param, const char* unit, const char* what) {
    ParamSpec p;
    p.name = param;
    p.min = 0.0;
    p.max = 10.0;  // far above any IMU or odometer; catches values in the wrong unit
    p.unit = unit;
    p.description = what;
    f.params.push_back(p);
  };
  density("gyro_noise_density", "rad/s/sqrt(Hz)", "gyroscope white noise");
  density("accel_noise_density", "m/s^2/sqrt(Hz)", "accelerometer white noise");
  density("gyro_bias_random_walk", "rad/s^2/sqrt(Hz)", "gyroscope bias random walk");
  density("accel_bias_random_walk", "m/s^3/sqrt(Hz)", "accelerometer bias random walk");
  if (odometer) {
    density("odom_speed_noise_density", "m/s/sqrt(Hz)", "odometer speed white noise");
    density("odom_scale_random_walk", "1/sqrt(s)", "odometer scale random walk");
  }
  return f;
}

}  // namespace

void registerAll(FactorRegistry& registry) {
  registry.add(gnssPosition());
  registry.add(betweenPose());
  registry.add(preintegration("imu_odom_preintegration", 19,
                              "IMU/odometer preintegration between keyframes i, j (paper eq. 5-9): "
                              "[d_alpha, d_beta, d_theta, d_ba, d_bg, d_phi, d_c]",
                              true));
  registry.add(preintegration("imu_preintegration", 15,
                              "IMU-only twin of imu_odom_preintegration (w/o ODO): the same rows without "
                              "d_phi and d_c",
                              false));
  registry.add(family("lidar_edge", 2, "LiDAR point-to-line distance, 2-D in the plane orthogonal to the line "
                                       "(paper eq. 10, 12), m"));
  registry.add(family("lidar_plane", 1, "LiDAR point-to-plane signed distance (paper eq. 11, 12), m"));
  registry.add(family("rail_plane", 3, "rail-track plane between scans k and k+1 (paper eq. 13-15), minimal "
                                       "[2 normal angles (rad), distance (m)]"));
  registry.add(family("heading", 1, "heading of a body axis against a reference, wrap(atan2(d_y, d_x) - psi_ref) with "
                                    "d = R_w_b a_b (rad); OLIS's straight-track constraint (not in the paper)"));
  registry.add(family("visual_point", 2, "point reprojection with inverse depth anchored in the first observing "
                                         "keyframe, normalized image plane (paper eq. 4, r_M)"));
  registry.add(family("depth_prior", 1, "inverse-depth prior from LiDAR depth association (paper Sec. IV-C), 1/m"));
  registry.add(family("lidar_depth", 1, "LiDAR depth of a visual point found in a later frame j than its anchor: "
                                        "1/z_j - 1/d_j (paper Sec. IV-C), 1/m"));
  registry.add(family("visual_line", 2, "signed distances of both segment endpoints to the projected line "
                                        "(paper eq. 16, which uses the midpoint only), normalized plane"));
  registry.add(family("vanishing_point", 2, "vanishing direction n_c x (R_c_w n_w) in 2 tangent coordinates "
                                            "(paper eq. 17)"));
  FactorFamily gnss_pre = gnssPosition();
  gnss_pre.name = "gnss_preintegrated";
  gnss_pre.description =
      "GNSS fix between keyframes k and k+1 through the partial preintegration t_k -> t_g, with lever arm "
      "(paper Sec. IV-D GNSS equation), m in W";
  registry.add(gnss_pre);
}

}  // namespace raillomer::factors
