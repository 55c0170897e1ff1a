// Camera model (issue 5): intrinsics, z-buffer geometry against analytic scenes, and image
// properties of rendered railway frames (corners, night, tunnel, rails and vanishing point, motion
// blur) checked with OpenCV.
#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "raillomer/sim/camera_model.h"
#include "raillomer/sim/config_error.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/simulated_stream.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace {
using raillomer::sim::CameraIntrinsics;
using raillomer::sim::CameraModel;
using raillomer::sim::CameraModelConfig;
using raillomer::sim::RenderConditions;
using raillomer::sim::Scene;
using raillomer::sim::SceneTriangle;
using raillomer::sim::SceneView;
using raillomer::sim::Surface;
using raillomer::sim::World;

constexpr double kPi = 3.14159265358979323846;

// Typical wide-angle lens: ~10 px of barrel distortion at the image corners of a 640 x 512
// sensor, plus small decentering.
CameraIntrinsics distortedIntrinsics() {
  CameraIntrinsics k;
  k.width = 640, k.height = 512;
  k.fx = 460.0, k.fy = 455.0, k.cx = 322.0, k.cy = 250.0;
  k.k1 = -0.28, k.k2 = 0.08, k.p1 = 1e-3, k.p2 = -7e-4;
  return k;
}

// Camera at p_w looking along W x (C: x right = -W y, y down = -W z, z forward = W x), pitched
// down by pitch_rad.
Eigen::Isometry3d forwardCamera(const Eigen::Vector3d& p_w, double pitch_rad) {
  Eigen::Matrix3d R_w_c0;
  R_w_c0.col(0) = -Eigen::Vector3d::UnitY();
  R_w_c0.col(1) = -Eigen::Vector3d::UnitZ();
  R_w_c0.col(2) = Eigen::Vector3d::UnitX();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_w_c0 * Eigen::AngleAxisd(-pitch_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = p_w;
  return T;
}

void addQuad(std::vector<SceneTriangle>* tris, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
             const Eigen::Vector3d& c, const Eigen::Vector3d& d, Surface s) {
  tris->push_back({a.cast<float>(), b.cast<float>(), c.cast<float>(), s});
  tris->push_back({a.cast<float>(), c.cast<float>(), d.cast<float>(), s});
}

// Axis-aligned box [lo, hi] as 12 triangles (vertices relative to the view origin).
void addBox(std::vector<SceneTriangle>* tris, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Surface s) {
  Eigen::Vector3d p[8];
  for (int i = 0; i < 8; ++i)
    p[i] = Eigen::Vector3d(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  addQuad(tris, p[0], p[1], p[3], p[2], s);
  addQuad(tris, p[4], p[5], p[7], p[6], s);
  addQuad(tris, p[0], p[1], p[5], p[4], s);
  addQuad(tris, p[2], p[3], p[7], p[6], s);
  addQuad(tris, p[0], p[2], p[6], p[4], s);
  addQuad(tris, p[1], p[3], p[7], p[5], s);
}

// Classifies every pixel by an analytic hit function evaluated at the pixel centre and at the
// 8 neighbours 1 px away: "interior" when all 9 hit, "exterior" when none does. Pixels in
// between straddle a silhouette and are not asserted (the rasterizer's nearest-pixel lookup may
// legitimately go either way there).
template <typename HitFn>
void checkDepthAgainstAnalytic(const CameraModel& cam, const std::vector<float>& depth, HitFn analytic_depth,
                               int* interior, int* exterior) {
  const CameraIntrinsics& k = cam.config().intrinsics;
  *interior = *exterior = 0;
  int bad_interior = 0, bad_exterior = 0;
  double worst_rel = 0.0;
  for (int v = 1; v + 1 < k.height; ++v) {
    for (int u = 1; u + 1 < k.width; ++u) {
      int hits = 0;
      double centre = 0.0;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          const double d = analytic_depth(k.unproject(Eigen::Vector2d(u + du, v + dv)));
          if (d > 0.0) ++hits;
          if (du == 0 && dv == 0) centre = d;
        }
      }
      const float got = depth[static_cast<std::size_t>(v) * k.width + u];
      if (hits == 9) {
        ++*interior;
        const double rel = std::abs(got - centre) / centre;
        worst_rel = std::max(worst_rel, rel);
        // Relative 1e-4: the depth is the exact plane intersection along the pixel's ray, from a
        // float-stored ray direction (~6e-8 relative) and stored as float (6e-8); even at a 1 deg
        // grazing angle that is ~6e-6, so 1e-4 only fails on a real geometry error.
        if (!(rel < 1e-4)) ++bad_interior;
      } else if (hits == 0) {
        ++*exterior;
        if (got != 0.0f) ++bad_exterior;
      }
    }
  }
  INFO("interior " << *interior << " (bad " << bad_interior << ", worst relative error " << worst_rel
                   << "), exterior " << *exterior << " (bad " << bad_exterior << ")");
  CHECK(bad_interior == 0);
  CHECK(bad_exterior == 0);
}

// A railway frame of a preset: world, scene, camera and the camera pose at time t.
struct RailFrame {
  raillomer::sim::Scenario scenario;
  std::unique_ptr<World> world;
  std::unique_ptr<Scene> scene;
  double t = 0.0, chainage_m = 0.0;
  SceneView view;

  RailFrame(const std::string& preset, double t_s)
      : scenario(raillomer::sim::test::loadPreset(preset)), t(t_s) {
    world = std::make_unique<World>(scenario);
    scene = std::make_unique<Scene>(world->track(), scenario.scene, scenario.seed);
    chainage_m = world->trajectory().state(t).chainage_m;
    // The view the camera needs: 50 m behind (triangles around the vehicle) to the render range.
    view = scene->view(chainage_m - 50.0, chainage_m + 350.0);
  }
  std::function<Eigen::Isometry3d(double)> pose() const {
    const raillomer::sim::Trajectory& traj = world->trajectory();
    const Eigen::Isometry3d T_b_c = scenario.rig.T_b_c;
    return [&traj, T_b_c](double time) { return traj.imuPose(time) * T_b_c; };
  }
  RenderConditions conditions(bool night) const {
    RenderConditions c;
    c.night = night;
    c.in_tunnel = world->track().inTunnel(chainage_m);
    return c;
  }
};

cv::Mat asMat(const raillomer::io::CameraImage& img) {
  return cv::Mat(img.height, img.width, CV_8U, const_cast<std::uint8_t*>(img.pixels.data())).clone();
}

double meanOf(const cv::Mat& m, const cv::Rect& r) { return cv::mean(m(r))[0]; }

// Mean squared gradient (central differences, gray^2 / px^2).
double gradientEnergy(const cv::Mat& gray) {
  cv::Mat f, gx, gy;
  gray.convertTo(f, CV_32F);
  cv::Sobel(f, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(f, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  return cv::mean(gx.mul(gx) + gy.mul(gy))[0];
}
}  // namespace

TEST_CASE("camera: unproject inverts project to 1e-6 px with radial-tangential distortion", "[sim][camera]") {
  const CameraIntrinsics k = distortedIntrinsics();

  // OpenCV's model written out by hand at one point (x' = x/z, y' = y/z, r^2 = x'^2 + y'^2).
  const Eigen::Vector3d p(0.9, -0.5, 2.0);
  const double x = p.x() / p.z(), y = p.y() / p.z(), r2 = x * x + y * y;
  const double radial = 1.0 + k.k1 * r2 + k.k2 * r2 * r2;
  const double xd = x * radial + 2.0 * k.p1 * x * y + k.p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + k.p1 * (r2 + 2.0 * y * y) + 2.0 * k.p2 * x * y;
  const Eigen::Vector2d uv = k.project(p);
  CHECK(uv.x() == Approx(k.fx * xd + k.cx).margin(1e-9));
  CHECK(uv.y() == Approx(k.fy * yd + k.cy).margin(1e-9));

  // The distortion is strong enough to matter: the corner pixel is > 20 px from its pinhole image.
  const Eigen::Vector3d corner_ray = k.unproject(Eigen::Vector2d(0.0, 0.0));
  const Eigen::Vector2d pinhole(k.fx * corner_ray.x() / corner_ray.z() + k.cx, k.fy * corner_ray.y() / corner_ray.z() + k.cy);
  CHECK((pinhole - Eigen::Vector2d(0.0, 0.0)).norm() > 20.0);

  double worst_px = 0.0, worst_ray = 0.0;
  for (int v = 0; v <= k.height; v += 8) {
    for (int u = 0; u <= k.width; u += 8) {
      const Eigen::Vector2d uv0(std::min(u, k.width - 1), std::min(v, k.height - 1));
      const Eigen::Vector3d ray = k.unproject(uv0);
      CHECK(ray.norm() == Approx(1.0).margin(1e-12));
      CHECK(ray.z() > 0.0);
      worst_px = std::max(worst_px, (k.project(3.7 * ray) - uv0).norm());
      // And the other way round: a point's ray comes back from its pixel.
      const Eigen::Vector3d q = Eigen::Vector3d(ray.x() + 0.01, ray.y() - 0.01, ray.z()) * 5.0;
      worst_ray = std::max(worst_ray, (k.unproject(k.project(q)) - q.normalized()).norm());
    }
  }
  INFO("worst pixel round trip " << worst_px << " px, worst ray round trip " << worst_ray);
  CHECK(worst_px < 1e-6);
  CHECK(worst_ray < 1e-9);  // rad; 1e-9 rad is 5e-7 px at f = 460 px
}

TEST_CASE("camera: depth map equals the analytic depth of a ground plane through a distorted lens",
          "[sim][camera]") {
  CameraModelConfig cfg;
  cfg.intrinsics = distortedIntrinsics();
  const CameraModel cam(cfg, 1);
  // Far from the W origin: the tile origin and the camera position are large, the geometry is not.
  const Eigen::Vector3d origin_w(25000.0, -13000.0, 40.0);
  const double x0 = 1.0, x1 = 120.0, y0 = -40.0, y1 = 30.0;  // quad on the plane z = 0 (view frame)
  std::vector<SceneTriangle> tris;
  addQuad(&tris, {x0, y0, 0.0}, {x1, y0, 0.0}, {x1, y1, 0.0}, {x0, y1, 0.0}, Surface::kBallast);
  const SceneView view = SceneView::fromTriangles(tris, origin_w);
  const Eigen::Isometry3d T_w_c = forwardCamera(origin_w + Eigen::Vector3d(0.0, 0.0, 1.7), 8.0 * kPi / 180.0);
  const std::vector<float> depth = cam.depthMap(0.0, view, [&](double) { return T_w_c; });

  const Eigen::Vector3d p_c_w = T_w_c.translation() - origin_w;  // camera in the view frame
  auto analytic = [&](const Eigen::Vector3d& ray_c) {
    const Eigen::Vector3d ray_w = T_w_c.linear() * ray_c;
    if (ray_w.z() >= 0.0) return 0.0;
    const double lambda = -p_c_w.z() / ray_w.z();
    const Eigen::Vector3d hit = p_c_w + lambda * ray_w;
    if (hit.x() < x0 || hit.x() > x1 || hit.y() < y0 || hit.y() > y1) return 0.0;
    return lambda * ray_c.z();  // depth along the optical axis
  };
  int interior = 0, exterior = 0;
  checkDepthAgainstAnalytic(cam, depth, analytic, &interior, &exterior);
  // Both classes are large (the plane fills the lower part of the image, the sky the upper).
  CHECK(interior > 50000);
  CHECK(exterior > 50000);
}

TEST_CASE("camera: a box lands on the pixels of its analytic silhouette with the right depth", "[sim][camera]") {
  CameraModelConfig cfg;
  cfg.intrinsics = distortedIntrinsics();
  const CameraModel cam(cfg, 2);
  const Eigen::Vector3d lo(8.0, -1.5, -0.5), hi(9.2, -0.3, 1.4);  // right of and ahead of the camera
  std::vector<SceneTriangle> tris;
  addBox(&tris, lo, hi, Surface::kBuilding);
  const SceneView view = SceneView::fromTriangles(tris);
  const Eigen::Isometry3d T_w_c = forwardCamera(Eigen::Vector3d(0.0, 0.0, 1.0), 0.05);
  const std::vector<float> depth = cam.depthMap(0.0, view, [&](double) { return T_w_c; });

  auto analytic = [&](const Eigen::Vector3d& ray_c) {  // slab test
    const Eigen::Vector3d o = T_w_c.translation(), d = T_w_c.linear() * ray_c;
    double t_in = 0.0, t_out = 1e9;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(d[a]) < 1e-15) {
        if (o[a] < lo[a] || o[a] > hi[a]) return 0.0;
        continue;
      }
      double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
      if (ta > tb) std::swap(ta, tb);
      t_in = std::max(t_in, ta), t_out = std::min(t_out, tb);
    }
    return t_in <= t_out ? t_in * ray_c.z() : 0.0;
  };
  int interior = 0, exterior = 0;
  checkDepthAgainstAnalytic(cam, depth, analytic, &interior, &exterior);
  CHECK(interior > 5000);  // the box covers ~70 x 110 px
  CHECK(exterior > 200000);

  // The rendered image agrees: the box (albedo 0.5, lit) differs from the sky behind it.
  const raillomer::io::CameraImage img = cam.render(0.0, RenderConditions{}, view, [&](double) { return T_w_c; });
  const cv::Mat m = asMat(img);
  const Eigen::Vector2d centre = cfg.intrinsics.project(T_w_c.inverse() * (0.5 * (lo + hi)));
  const Eigen::Vector2d sky = cfg.intrinsics.project(T_w_c.inverse() * Eigen::Vector3d(50.0, 0.0, 20.0));
  const double box_gray = meanOf(m, cv::Rect(int(centre.x()) - 5, int(centre.y()) - 5, 11, 11));
  const double sky_gray = meanOf(m, cv::Rect(int(sky.x()) - 5, int(sky.y()) - 5, 11, 11));
  INFO("box " << box_gray << ", sky " << sky_gray);
  CHECK(std::abs(box_gray - sky_gray) > 30.0);
}

TEST_CASE("camera: rendering is deterministic and independent of the thread count", "[sim][camera]") {
  CameraModelConfig cfg;
  cfg.intrinsics = distortedIntrinsics();
  std::vector<SceneTriangle> tris;
  addQuad(&tris, {1.0, -20.0, 0.0}, {80.0, -20.0, 0.0}, {80.0, 20.0, 0.0}, {1.0, 20.0, 0.0}, Surface::kBallast);
  addBox(&tris, {10.0, -2.0, 0.0}, {11.0, -1.0, 3.0}, Surface::kMast);
  const SceneView view = SceneView::fromTriangles(tris);
  const Eigen::Isometry3d T_w_c = forwardCamera(Eigen::Vector3d(0.0, 0.0, 1.7), 0.1);
  auto pose = [&](double) { return T_w_c; };
  cfg.threads = 1;
  const CameraModel one(cfg, 9);
  cfg.threads = 3;
  const CameraModel three(cfg, 9);
  const auto a = one.render(1.25, RenderConditions{}, view, pose);
  const auto b = one.render(1.25, RenderConditions{}, view, pose);
  const auto c = three.render(1.25, RenderConditions{}, view, pose);
  const auto d = one.render(1.35, RenderConditions{}, view, pose);  // other time: other noise
  const bool same_again = a.pixels == b.pixels, same_threads = a.pixels == c.pixels, other_time = a.pixels != d.pixels;
  const bool same_depth = one.depthMap(1.25, view, pose) == three.depthMap(1.25, view, pose);
  CHECK(same_again);
  CHECK(same_threads);
  CHECK(other_time);
  CHECK(same_depth);
}

TEST_CASE("camera: an unusable configuration throws ConfigError naming the field", "[sim][camera]") {
  CameraModelConfig cfg;
  cfg.intrinsics.fx = 0.0;
  CHECK_THROWS_WITH(CameraModel(cfg, 1), Catch::Contains("intrinsics.fx"));
  cfg = CameraModelConfig{};
  cfg.threads = 0;
  CHECK_THROWS_AS(CameraModel(cfg, 1), raillomer::sim::ConfigError);
  cfg = CameraModelConfig{};
  cfg.exposure_s = 0.2;  // longer than the 0.1 s frame period
  CHECK_THROWS_WITH(CameraModel(cfg, 1), Catch::Contains("exposure_s"));
  cfg = CameraModelConfig{};
  cfg.exact_fallback_range_m = -1.0;
  CHECK_THROWS_WITH(CameraModel(cfg, 1), Catch::Contains("exact_fallback_range_m"));
}

TEST_CASE("camera: the z-buffer fallback for sub-pixel geometry agrees with exact ray casts", "[sim][camera]") {
  // The same railway frame with every ambiguous ray cast exactly (exact_fallback_range_m huge)
  // and with the default (z-buffer interpolation beyond it): only the ~2 % ambiguous rays beyond
  // the range may differ, and there the interpolated depth is that of the sampled neighbours.
  const RailFrame f("sim-test-straight", 12.0);
  CameraModelConfig exact_cfg = f.scenario.rig.camera;
  exact_cfg.exact_fallback_range_m = 1e9;
  const CameraModel fast(f.scenario.rig.camera, f.scenario.seed), exact(exact_cfg, f.scenario.seed);
  const std::vector<float> d_fast = fast.depthMap(f.t, f.view, f.pose());
  const std::vector<float> d_exact = exact.depthMap(f.t, f.view, f.pose());
  REQUIRE(d_fast.size() == d_exact.size());
  const double range_m = f.scenario.rig.camera.exact_fallback_range_m;
  std::size_t hit = 0, differ = 0, far_differ = 0, near_differ = 0;
  for (std::size_t i = 0; i < d_fast.size(); ++i) {
    if (d_exact[i] > 0.0f) ++hit;
    // 5 %: well above float rounding, well below a jump to another surface at a silhouette.
    const bool same = (d_fast[i] == 0.0f) == (d_exact[i] == 0.0f) &&
                      std::abs(d_fast[i] - d_exact[i]) <= 0.05f * std::max(d_fast[i], d_exact[i]);
    if (same) continue;
    ++differ;
    if (std::min(d_fast[i], d_exact[i]) > 0.8 * range_m) ++far_differ;  // interpolated 1/z is within the samples
    else ++near_differ;
  }
  INFO("pixels hit " << hit << ", differing by > 5 % " << differ << " (" << far_differ << " beyond ~the range, "
                     << near_differ << " nearer)");
  REQUIRE(hit > d_fast.size() / 4);
  // Below 0.5 % of the hit pixels differ (the ambiguous rays are ~2 %, most interpolate well;
  // measured 0.12 %, so 0.5 % fails on a broken fallback, not on a scene change) ...
  CHECK(static_cast<double>(differ) < 0.005 * static_cast<double>(hit));
  // ... and nearer than the range every ray is exact (a pixel can only differ where one of the
  // two depths is beyond ~the range: the fallback decision uses the interpolated depth).
  CHECK(near_differ == 0);
}

TEST_CASE("camera: a day image of sim-test-straight offers enough corners for tracking", "[sim][camera]") {
  const RailFrame f("sim-test-straight", 12.0);
  const CameraModel cam(f.scenario.rig.camera, f.scenario.seed);
  const cv::Mat img = asMat(cam.render(f.t, f.conditions(false), f.view, f.pose()));
  std::vector<cv::Point2f> corners;
  // Shi-Tomasi as a KLT front end uses it: up to 500 corners, quality 1 % of the best, 20 px apart.
  cv::goodFeaturesToTrack(img, corners, 500, 0.01, 20.0);
  // N = 150: VINS-Mono's default feature budget (max_cnt 150 at min_dist 30 px on 752 x 480); at
  // 20 px spacing a 640 x 512 image must offer at least that many for a front end to fill its
  // budget from one frame.
  INFO("corners: " << corners.size());
  CHECK(corners.size() >= 150);
  // Spread: corners in the lower (track) half and in the upper half (masts, clutter, skyline).
  const auto lower = std::count_if(corners.begin(), corners.end(), [&](const cv::Point2f& p) { return p.y > img.rows / 2; });
  INFO("lower half: " << lower);
  CHECK(lower >= 50);
}

TEST_CASE("camera: night is darker than day but the headlights light the near field", "[sim][camera]") {
  const RailFrame f("sim-test-straight", 12.0);
  CameraModelConfig cfg = f.scenario.rig.camera;
  const CameraModel cam(cfg, f.scenario.seed);
  cfg.lighting.headlight_intensity = 0.0;
  const CameraModel no_headlights(cfg, f.scenario.seed);
  const cv::Mat day = asMat(cam.render(f.t, f.conditions(false), f.view, f.pose()));
  const cv::Mat night = asMat(cam.render(f.t, f.conditions(true), f.view, f.pose()));
  const cv::Mat dark = asMat(no_headlights.render(f.t, f.conditions(true), f.view, f.pose()));
  const cv::Rect whole(0, 0, day.cols, day.rows);
  // Near field: the track bed just ahead (bottom fifth of the image, central half of the columns).
  const cv::Rect near_field(day.cols / 4, day.rows * 4 / 5, day.cols / 2, day.rows / 5);
  const double day_mean = meanOf(day, whole), night_mean = meanOf(night, whole);
  const double lit = meanOf(night, near_field), unlit = meanOf(dark, near_field);
  INFO("mean day " << day_mean << ", night " << night_mean << "; near field lit " << lit << ", unlit " << unlit);
  CHECK(night_mean < 0.5 * day_mean);
  // Lit near field: clearly visible (> 40 gray) and > 30 gray above the ambient-only image.
  CHECK(lit > 40.0);
  CHECK(lit - unlit > 30.0);
}

TEST_CASE("camera: a frame inside the sim-test-tunnel tunnel shows lamps and lit walls", "[sim][camera]") {
  // 100 km/h from chainage 10: at t = 15 s the vehicle is at ~427 m, inside the tunnel (300-600 m).
  const RailFrame f("sim-test-tunnel", 15.0);
  REQUIRE(f.world->track().inTunnel(f.chainage_m));
  CameraModelConfig cfg = f.scenario.rig.camera;
  const CameraModel cam(cfg, f.scenario.seed);
  cfg.lighting.lamp_intensity = 0.0;
  cfg.lighting.lamp_radiance = 0.0;
  const CameraModel lamps_off(cfg, f.scenario.seed);
  const RenderConditions c = f.conditions(false);  // day outside, but in a tunnel
  REQUIRE(c.in_tunnel);
  const cv::Mat img = asMat(cam.render(f.t, c, f.view, f.pose()));
  const cv::Mat off = asMat(lamps_off.render(f.t, c, f.view, f.pose()));
  const std::vector<float> depth = cam.depthMap(f.t, f.view, f.pose());
  const double hit_fraction =
      static_cast<double>(std::count_if(depth.begin(), depth.end(), [](float d) { return d > 0.0f; })) / depth.size();
  const int bright = cv::countNonZero(img >= 250);
  const cv::Rect upper(0, 0, img.cols, img.rows / 2);  // tunnel walls and crown
  const double wall = meanOf(img, upper), wall_off = meanOf(off, upper);
  INFO("hit fraction " << hit_fraction << ", saturated pixels " << bright << ", upper half " << wall
                       << " (lamps off " << wall_off << ")");
  CHECK(hit_fraction > 0.95);  // inside the tunnel nearly every ray hits the lining
  CHECK(bright >= 20);         // lamps are emissive and saturate
  CHECK(wall - wall_off > 5.0);  // lamps light the lining
}

TEST_CASE("camera: LSD finds both rails and their lines meet at the vanishing point", "[sim][camera]") {
  const RailFrame f("sim-test-straight", 12.0);
  const CameraModelConfig& cfg = f.scenario.rig.camera;
  const CameraIntrinsics& k = cfg.intrinsics;
  const CameraModel cam(cfg, f.scenario.seed);
  const cv::Mat img = asMat(cam.render(f.t, f.conditions(false), f.view, f.pose()));

  // Undistort to the pinhole with the same fx, fy, cx, cy (straight lines stay straight).
  cv::Mat map_x(img.rows, img.cols, CV_32F), map_y(img.rows, img.cols, CV_32F);
  for (int v = 0; v < img.rows; ++v) {
    for (int u = 0; u < img.cols; ++u) {
      const Eigen::Vector2d d = k.project(Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0));
      map_x.at<float>(v, u) = static_cast<float>(d.x());
      map_y.at<float>(v, u) = static_cast<float>(d.y());
    }
  }
  cv::Mat pinhole;
  cv::remap(img, pinhole, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));

  const Eigen::Isometry3d T_c_w = f.pose()(f.t).inverse();
  auto pinholeProject = [&](const Eigen::Vector3d& p_c) {
    return Eigen::Vector2d(k.fx * p_c.x() / p_c.z() + k.cx, k.fy * p_c.y() / p_c.z() + k.cy);
  };
  // Vanishing point: the track direction at infinity (tangent of the straight at the camera).
  const Eigen::Vector3d dir_c = T_c_w.linear() * f.world->track().frame(f.chainage_m).col(0);
  const Eigen::Vector2d vp = pinholeProject(dir_c);

  cv::Ptr<cv::LineSegmentDetector> lsd = cv::createLineSegmentDetector(cv::LSD_REFINE_STD);
  std::vector<cv::Vec4f> segments;
  lsd->detect(pinhole, segments);

  // Per rail: the expected image line through the rail-head centre 8 m and 40 m ahead. LSD
  // segments of >= 10 px below the horizon whose end points are both within 5 px of that line
  // are that rail's edges (the head is 73 mm wide, ~4 px at 8 m; the web and foot edges run
  // parallel within a few px; the ballast, sleeper and platform edges are further away or cross
  // the line).
  constexpr double kMinSegmentPx = 10.0, kRailTolerancePx = 5.0;
  Eigen::Vector2d rail_line_point[2], rail_line_dir[2];
  int found[2] = {0, 0};
  double length_px[2] = {0.0, 0.0};
  for (int side = 0; side < 2; ++side) {
    const auto rs = side == 0 ? raillomer::sim::RailSide::kLeft : raillomer::sim::RailSide::kRight;
    const Eigen::Vector2d a = pinholeProject(T_c_w * f.world->track().railHead(f.chainage_m + 8.0, rs));
    const Eigen::Vector2d b = pinholeProject(T_c_w * f.world->track().railHead(f.chainage_m + 40.0, rs));
    const Eigen::Vector2d n = Eigen::Vector2d(-(b - a).y(), (b - a).x()).normalized();
    // Weighted total least squares over the matching segments' end points.
    std::vector<std::pair<Eigen::Vector2d, double>> pts;
    for (const cv::Vec4f& s : segments) {
      const Eigen::Vector2d p(s[0], s[1]), q(s[2], s[3]);
      const double len = (q - p).norm();
      if (len < kMinSegmentPx || p.y() < vp.y() + 10.0 || q.y() < vp.y() + 10.0) continue;
      if (std::abs(n.dot(p - a)) > kRailTolerancePx || std::abs(n.dot(q - a)) > kRailTolerancePx) continue;
      pts.push_back({p, len});
      pts.push_back({q, len});
      ++found[side];
      length_px[side] += len;
    }
    if (pts.empty()) continue;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    double wsum = 0.0;
    for (const auto& [p, w] : pts) mean += w * p, wsum += w;
    mean /= wsum;
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto& [p, w] : pts) cov += w * (p - mean) * (p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    rail_line_point[side] = mean;
    rail_line_dir[side] = es.eigenvectors().col(1);
  }
  INFO("segments " << segments.size() << "; left rail " << found[0] << " segments, " << length_px[0]
                   << " px; right rail " << found[1] << " segments, " << length_px[1] << " px");
  // Each rail is found over >= 150 px of its length (the rails span ~250 px from the bottom of
  // the image to the horizon).
  REQUIRE(length_px[0] >= 150.0);
  REQUIRE(length_px[1] >= 150.0);
  // Intersection of the two fitted lines.
  Eigen::Matrix2d A;
  A.col(0) = rail_line_dir[0];
  A.col(1) = -rail_line_dir[1];
  const Eigen::Vector2d st = A.colPivHouseholderQr().solve(rail_line_point[1] - rail_line_point[0]);
  const Eigen::Vector2d meet = rail_line_point[0] + st[0] * rail_line_dir[0];
  INFO("rails meet at " << meet.transpose() << ", vanishing point " << vp.transpose());
  // 5 px: the grade change at 200 m (4 per mille) tilts the far rails by ~2 px at f = 480, the
  // car body's pitch/roll on its suspension and the track irregularities add < 1 px, and the LSD
  // edge fit a further ~1 px.
  CHECK((meet - vp).norm() < 5.0);
}

TEST_CASE("camera: motion blur at speed reduces the gradient energy", "[sim][camera]") {
  // sim-test-tunnel runs at 100 km/h; at t = 3 s the vehicle is at ~93 m, before the tunnel.
  const RailFrame f("sim-test-tunnel", 3.0);
  REQUIRE_FALSE(f.world->track().inTunnel(f.chainage_m));
  CameraModelConfig cfg = f.scenario.rig.camera;
  // 8 ms: 22 cm of travel, the near field moves ~15 px during the exposure. The light levels are
  // scaled down by the same factor (a neutral-density filter) so the image is exposed like the
  // rig's and not saturated.
  const double nd = cfg.exposure_s / 0.008;
  cfg.exposure_s = 0.008;
  cfg.lighting.sun_irradiance *= nd;
  cfg.lighting.sky_irradiance *= nd;
  cfg.lighting.sky_radiance_zenith *= nd;
  cfg.lighting.sky_radiance_horizon *= nd;
  cfg.noise_sigma_day = 0.0;  // noise would add the same gradient energy to both
  cfg.motion_blur = false;
  const CameraModel sharp(cfg, f.scenario.seed);
  cfg.motion_blur = true;
  cfg.blur_samples = 8;
  const CameraModel blurred(cfg, f.scenario.seed);
  const cv::Mat a = asMat(sharp.render(f.t, f.conditions(false), f.view, f.pose()));
  const cv::Mat b = asMat(blurred.render(f.t, f.conditions(false), f.view, f.pose()));
  // Near field (bottom third: track bed 3-6 m ahead, image motion ~10-20 px during the exposure)
  // and far field (the band just below the horizon, > 30 m away, < 2 px).
  const cv::Rect near_rows(0, a.rows * 2 / 3, a.cols, a.rows / 3);
  const cv::Rect far_rows(0, a.rows / 2, a.cols, a.rows / 12);
  const double ea = gradientEnergy(a(near_rows)), eb = gradientEnergy(b(near_rows));
  const double fa = gradientEnergy(a(far_rows)), fb = gradientEnergy(b(far_rows));
  const double ma = cv::mean(a)[0], mb = cv::mean(b)[0];
  INFO("near-field gradient energy sharp " << ea << ", blurred " << eb << "; far field " << fa << " / " << fb
                                           << "; mean gray " << ma << " / " << mb);
  // Blur of ~15 px smears the near field's texture and the sleeper edges (across the motion),
  // but the rails and ballast shoulders run towards the focus of expansion, i.e. along the image
  // motion, and keep their gradients: measured ~50 % of the energy left, asserted < 70 %.
  CHECK(eb < 0.7 * ea);
  // The far field moves < 2 px and keeps > 90 % of its energy (measured ~98 %).
  CHECK(fb > 0.9 * fa);
  // Averaging over the exposure keeps the brightness (within 2 %: saturation and clipping).
  CHECK(std::abs(mb - ma) < 0.02 * ma);
}
