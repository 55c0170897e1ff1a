// LiDAR and camera see the same scene (issue 5): every LiDAR point of a frame, moved into the
// camera frame and projected, lands on a pixel whose depth-map depth is the point's depth.
#include <algorithm>
#include <cmath>
#include <vector>

#include "raillomer/sim/camera_model.h"
#include "raillomer/sim/lidar_model.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/simulated_stream.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

TEST_CASE("camera: LiDAR points projected into the image hit pixels of their own depth", "[sim][camera]") {
  const raillomer::sim::Scenario sc = raillomer::sim::test::loadPreset("sim-test-straight");
  const raillomer::sim::World world(sc);
  const raillomer::sim::Scene scene(world.track(), sc.scene, sc.seed);
  const raillomer::sim::Trajectory& traj = world.trajectory();
  // t in [0, 2) s is the initial dwell: the vehicle stands still (no motion between the LiDAR's
  // 0.1 s of point times and the camera's mid-exposure instant).
  const double t_lidar = 0.5, t_camera = t_lidar + 0.05;
  REQUIRE(traj.state(t_camera).speed_mps == 0.0);
  const double s = traj.state(t_camera).chainage_m;
  // One view for both: the LiDAR needs 300 m around it, the camera 350 m ahead.
  const raillomer::sim::SceneView view = scene.view(s - 300.0, s + 350.0);

  const raillomer::sim::LidarModel lidar(sc.rig.lidar, sc.seed);
  const raillomer::sim::CameraModel camera(sc.rig.camera, sc.seed);
  const Eigen::Isometry3d T_b_l = sc.rig.T_b_l, T_b_c = sc.rig.T_b_c;
  const raillomer::io::LidarFrame frame =
      lidar.frame(t_lidar, view, [&](double t) { return traj.imuPose(t) * T_b_l; });
  const std::vector<float> depth = camera.depthMap(t_camera, view, [&](double t) { return traj.imuPose(t) * T_b_c; });
  const raillomer::sim::CameraIntrinsics& k = camera.config().intrinsics;
  const Eigen::Isometry3d T_c_w = (traj.imuPose(t_camera) * T_b_c).inverse();

  // 3-sigma range noise; the depth error of a point is at most its range error.
  const double range_tolerance_m = 3.0 * sc.rig.lidar.range_noise_m;
  // A pixel is at a depth discontinuity when a neighbour is empty or more than 20 % nearer or
  // farther (edges of sleepers, rails, masts, buildings): there the 0.05 deg angular noise of the
  // beam (~0.4 px) and the 10 cm LiDAR-camera parallax can legitimately put a point on the
  // other surface.
  constexpr double kDiscontinuityRatio = 0.2;
  auto depthAt = [&](int u, int v) { return static_cast<double>(depth[static_cast<std::size_t>(v) * k.width + u]); };

  // Pixels whose depth changes by less than this across one pixel (surfaces facing the sensors)
  // measure the LiDAR-camera depth bias without the angular-noise spread of grazing surfaces.
  constexpr double kFlatStepM = 0.02;
  int in_image = 0, discontinuity = 0, checked = 0, consistent = 0, flat = 0;
  double signed_sum = 0.0;
  std::vector<double> errors;
  for (const raillomer::io::LidarPoint& p : frame.points) {
    const Eigen::Isometry3d T_w_l = traj.imuPose(frame.t + p.time_offset_s) * T_b_l;
    const Eigen::Vector3d p_c = T_c_w * (T_w_l * Eigen::Vector3d(p.x, p.y, p.z));
    if (p_c.z() <= camera.config().near_clip_m) continue;
    const Eigen::Vector2d uv = k.project(p_c);
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    if (u < 1 || v < 1 || u + 1 >= k.width || v + 1 >= k.height) continue;
    ++in_image;
    const double d = depthAt(u, v);
    bool edge = d <= 0.0;
    double max_step = 0.0;  // the depth change across one pixel around (u, v)
    for (int dv = -1; dv <= 1 && !edge; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        const double dn = depthAt(u + du, v + dv);
        if (dn <= 0.0 || std::abs(dn - d) > kDiscontinuityRatio * d) edge = true;
        max_step = std::max(max_step, std::abs(dn - d));
      }
    }
    if (edge) {
      ++discontinuity;
      continue;
    }
    ++checked;
    if (max_step < kFlatStepM) {
      signed_sum += p_c.z() - d;
      ++flat;
    }
    const double err = std::abs(d - p_c.z());
    errors.push_back(err);
    if (err <= range_tolerance_m + max_step) ++consistent;
  }
  std::sort(errors.begin(), errors.end());
  const double median = errors.empty() ? 0.0 : errors[errors.size() / 2];
  const double p95 = errors.empty() ? 0.0 : errors[errors.size() * 95 / 100];
  const double fraction = checked > 0 ? static_cast<double>(consistent) / checked : 0.0;
  INFO("points " << frame.points.size() << ", in image " << in_image << ", at discontinuities " << discontinuity
                 << ", checked " << checked << ", consistent " << consistent << " (" << 100.0 * fraction
                 << " %), |depth error| median " << median << " m, 95th percentile " << p95
                 << " m; mean signed error (LiDAR - camera) on " << flat << " flat-pixel points "
                 << (flat > 0 ? signed_sum / flat : 0.0) << " m");
  // The comparison is meaningful: most of the frame's points are in the image and checked.
  CHECK(in_image > static_cast<int>(frame.points.size()) / 2);
  CHECK(checked > in_image / 2);
  CHECK(fraction >= 0.95);
  // No systematic offset between the two sensors' geometry: the range noise is zero-mean, so
  // the mean over >= 1000 points is within 1 cm (its standard error is ~2 cm / sqrt(1000) =
  // 0.6 mm; 1 cm also allows for the angular noise on slightly slanted surfaces).
  REQUIRE(flat >= 1000);
  CHECK(std::abs(signed_sum / flat) < 0.01);
}
