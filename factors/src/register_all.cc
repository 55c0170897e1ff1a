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

}  // namespace

void registerAll(FactorRegistry& registry) {
  registry.add(gnssPosition());
  registry.add(betweenPose());
}

}  // namespace raillomer::factors
