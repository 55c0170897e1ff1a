// Rail extractor on simulated LiDAR frames (sim::Scene + sim::LidarModel, Livox-Horizon-like):
// detection rate and plane error at straights (sim-test-straight, which runs between two station
// platforms), a canted curve (sim-test-curve: 400 m, 120 mm cant) and a station turnout.
//
// Truth: the least-squares plane through the actual rail heads (Track::railHeadActual, both rails,
// every 0.25 m) over the chainage interval where the extractor found rail points, expressed in L at
// the frame start. The frames are deskewed to the frame start with the true poses (what the LiDAR
// front end does with the IMU); raw frames are checked separately.

#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "raillomer/rail/rail_extractor.h"
#include "raillomer/sim/lidar_model.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/simulated_stream.h"
#include "sim_test_util.h"
#include "raillomer_catch.h"

namespace rr = raillomer::rail;
namespace rs = raillomer::sim;

namespace {

struct FrameResult {
  double chainage_m = 0.0;
  rr::RailDetection det;
  double angle_err_rad = 0.0, offset_err_m = 0.0;  // found frames only
  // Signed tilt error about the track axis (rad, found frames only): the detected plane's lateral
  // axis (n x along, pointing left) along the true normal, i.e. the cross-level error as
  // factors::CrossLevelFactor sees it (> 0: the left rail appears higher).
  double cross_level_err_rad = 0.0;
};

// A found plane is "bad" when its error is inconsistent with its own suggested sigma (beyond
// 4 sigma in angle or offset: for a Gaussian, 6e-5 per frame and component) or beyond hard caps
// (10 mrad, 5 cm) whatever its sigma. Bad planes must never be returned.
constexpr double kBadSigmas = 4.0;
constexpr double kCapAngleRad = 0.010;
constexpr double kCapOffsetM = 0.05;

struct Summary {
  int frames = 0, found = 0, bad = 0;
  double max_angle_rad = 0.0, max_offset_m = 0.0, sum_angle2 = 0.0, sum_offset2 = 0.0;
  double sum_norm_angle2 = 0.0, sum_norm_offset2 = 0.0;  // errors over the suggested sigmas
  void add(const FrameResult& r) {
    ++frames;
    if (!r.det.found()) return;
    ++found;
    max_angle_rad = std::max(max_angle_rad, r.angle_err_rad);
    max_offset_m = std::max(max_offset_m, r.offset_err_m);
    sum_angle2 += r.angle_err_rad * r.angle_err_rad;
    sum_offset2 += r.offset_err_m * r.offset_err_m;
    const double na = r.angle_err_rad / r.det.sigma_angle_rad, no = r.offset_err_m / r.det.sigma_offset_m;
    sum_norm_angle2 += na * na;
    sum_norm_offset2 += no * no;
    if (na > kBadSigmas || no > kBadSigmas || r.angle_err_rad > kCapAngleRad || r.offset_err_m > kCapOffsetM) ++bad;
  }
  double normRmsAngle() const { return std::sqrt(sum_norm_angle2 / std::max(found, 1)); }
  double normRmsOffset() const { return std::sqrt(sum_norm_offset2 / std::max(found, 1)); }
  void print(const char* what) const {
    std::printf("[rail][sim] %-30s found %d / %d (%.0f %%), angle err rms %.2f max %.2f mrad, offset err rms %.1f "
                "max %.1f mm, err/sigma rms %.2f (angle) %.2f (offset), bad %d\n",
                what, found, frames, 100.0 * found / std::max(frames, 1),
                1e3 * std::sqrt(sum_angle2 / std::max(found, 1)), 1e3 * max_angle_rad,
                1e3 * std::sqrt(sum_offset2 / std::max(found, 1)), 1e3 * max_offset_m, normRmsAngle(), normRmsOffset(),
                bad);
  }
  // No bad plane, and the suggested sigmas are honest: rms(error / sigma) within [0.4, 1.5]
  // (with >= 20 frames the sample rms is within ~+-20 % of its expectation; the rest allows for
  // the model floors, which dominate in some frames and are only approximate).
  void checkConsistent() const {
    CHECK(bad == 0);
    CHECK(normRmsAngle() < 1.5);
    CHECK(normRmsOffset() < 1.5);
    CHECK(normRmsAngle() > 0.4);
    CHECK(normRmsOffset() > 0.4);
  }
};

class SimRail {
 public:
  // `edit` may change the scenario (e.g. its rig) and the extractor's configuration first.
  explicit SimRail(const std::string& preset,
                   const std::function<void(rs::Scenario&, rr::RailExtractorConfig&)>& edit = {})
      : sc_(rs::test::loadPreset(preset)) {
    rr::RailExtractorConfig c;
    if (edit) edit(sc_, c);
    world_ = std::make_unique<rs::World>(sc_);
    scene_ = std::make_unique<rs::Scene>(world_->track(), sc_.scene, sc_.seed);
    lidar_ = std::make_unique<rs::LidarModel>(sc_.rig.lidar, sc_.seed);
    c.T_track_l = sc_.rig.T_v_b * sc_.rig.T_b_l;  // nominal mounting from the rig
    extractor_ = std::make_unique<rr::RailExtractor>(c);
  }
  const rs::Scenario& scenario() const { return sc_; }
  const rs::World& world() const { return *world_; }
  const rr::RailExtractor& extractor() const { return *extractor_; }

  // The moving vehicle's frame starting at t; deskewed to the frame start, or raw.
  // `other`: an extractor of the same mounting to run instead of the fixture's.
  FrameResult movingFrame(double t, bool deskew, const rr::RailExtractor* other = nullptr) const {
    const rs::Trajectory& traj = world_->trajectory();
    auto T_w_l = [&](double tt) { return traj.imuPose(tt) * sc_.rig.T_b_l; };
    const double s = traj.state(t).chainage_m;
    raillomer::io::LidarFrame f = lidar_->frame(t, view(s), T_w_l);
    const Eigen::Isometry3d T_w_l0 = T_w_l(t);
    Eigen::Isometry3d T_l_w_truth = T_w_l0.inverse();
    if (deskew) {
      const Eigen::Isometry3d T_l0_w = T_w_l0.inverse();
      for (auto& p : f.points) {
        const Eigen::Vector3d q = T_l0_w * (T_w_l(t + p.time_offset_s) * Eigen::Vector3d(p.x, p.y, p.z));
        p.x = static_cast<float>(q.x());
        p.y = static_cast<float>(q.y());
        p.z = static_cast<float>(q.z());
      }
    } else {
      T_l_w_truth = T_w_l(t + 0.5 * f.duration_s).inverse();  // raw: the sensor mid-frame
    }
    return evaluate(f, s, T_l_w_truth, other ? *other : *extractor_);
  }

  // A standing vehicle on the design centreline at chainage s (turnout scans).
  FrameResult standingFrame(double s, double t) const {
    const rs::Track& tr = world_->track();
    Eigen::Isometry3d T_w_v = Eigen::Isometry3d::Identity();
    T_w_v.linear() = tr.frame(s);
    T_w_v.translation() = tr.centreline(s);
    const Eigen::Isometry3d T_w_l = T_w_v * sc_.rig.T_v_b * sc_.rig.T_b_l;
    const raillomer::io::LidarFrame f = lidar_->frame(t, view(s), [&](double) { return T_w_l; });
    return evaluate(f, s, T_w_l.inverse(), *extractor_);
  }

 private:
  // The extractor only needs the bed within ~50 m; the view covers 120 m ahead (far returns
  // beyond are dropped, which changes nothing on the track bed) to keep the test fast.
  rs::SceneView view(double s) const { return scene_->view(s - 20.0, s + 120.0); }

  FrameResult evaluate(const raillomer::io::LidarFrame& f, double s_v, const Eigen::Isometry3d& T_l_w,
                       const rr::RailExtractor& extractor) const {
    FrameResult r;
    r.chainage_m = s_v;
    r.det = extractor.extract(f);
    if (!r.det.found()) return r;
    // Truth plane over the chainage interval of the rail points (T's x is along the track from
    // the vehicle origin, which is on the centreline at s_v).
    const double x0 = std::min(r.det.left.x_min_m, r.det.right.x_min_m);
    const double x1 = std::max(r.det.left.x_max_m, r.det.right.x_max_m);
    std::vector<Eigen::Vector3d> heads_l;
    for (double s = s_v + x0; s <= s_v + x1; s += 0.25)
      for (rs::RailSide side : {rs::RailSide::kLeft, rs::RailSide::kRight})
        heads_l.push_back(T_l_w * world_->track().railHeadActual(s, side));
    Eigen::Vector3d n;
    double d = 0.0;
    REQUIRE(rr::fitPlaneLeastSquares(heads_l, &n, &d));
    r.angle_err_rad = std::atan2(r.det.n_l.cross(n).norm(), r.det.n_l.dot(n));
    r.offset_err_m = std::abs(r.det.d_l - d);
    const Eigen::Vector3d along_l = T_l_w.linear() * world_->track().frame(s_v).col(0);
    r.cross_level_err_rad = r.det.n_l.cross(along_l).normalized().dot(n);
    return r;
  }

  rs::Scenario sc_;
  std::unique_ptr<rs::World> world_;
  std::unique_ptr<rs::Scene> scene_;
  std::unique_ptr<rs::LidarModel> lidar_;
  std::unique_ptr<rr::RailExtractor> extractor_;
};

void printFrame(const FrameResult& r) {
  std::printf("[rail][sim]   s %7.1f m %-15s err %.2f mrad %.1f mm gauge %.3f inliers %zu/%zu rms %.1f mm seed %.1f "
              "sigma %.2f mrad %.1f mm %s\n",
              r.chainage_m, rr::railStatusName(r.det.status), 1e3 * r.angle_err_rad, 1e3 * r.offset_err_m,
              r.det.gauge_m, r.det.left.inliers, r.det.right.inliers, 1e3 * r.det.plane_rms_m, r.det.seed_start_m,
              1e3 * r.det.sigma_angle_rad, 1e3 * r.det.sigma_offset_m, r.det.detail.c_str());
}

}  // namespace

TEST_CASE("rail plane on simulated straight-track frames between platforms", "[rail][sim]") {
  const SimRail sim("sim-test-straight");
  Summary sum;
  for (double t = 1.0; t < 28.0; t += 0.5) {
    const FrameResult r = sim.movingFrame(t, true);
    printFrame(r);
    sum.add(r);
  }
  sum.print("sim-test-straight (deskewed)");
  sum.checkConsistent();
  // A straight plain line with platforms beside it: the rails are in view in every frame; a frame
  // may be refused when the 0.1 s pattern leaves a rail with too few or too short a run of points.
  CHECK(sum.found >= 0.85 * sum.frames);
}

TEST_CASE("a LiDAR beside the track: the plane through the outer half of each rail head is level, all points tilt it",
          "[rail][sim]") {
  // sim-test-straight with the rig of sim-ch-*: the LiDAR 1.2 m left of the centre line, 0.45 m
  // outside the left rail. With every rail point in the plane (plane_outward_margin_m < 0, the
  // shipped value) the right rail comes out low: the plane's cross level is off by a few mrad, the
  // same sign in every frame. A consecutive-frame rail-plane factor (eq. 15) does not see a
  // constant error; factors::CrossLevelFactor, which holds the plane level on a straight, does.
  // plane_outward_margin_m 0 (the outer half of each head, clear of the gauge faces) removes most
  // of it: the inner halves carry the bias. (Measured: the half of each head away from the LiDAR,
  // i.e. the left rail's inner half here, left 1.5 mrad; the outer halves 0.3 mrad.)
  rr::RailExtractorConfig outer;
  const SimRail sim("sim-test-straight", [&](rs::Scenario& s, rr::RailExtractorConfig& c) {
    s.rig = rs::test::loadPreset("sim-ch-short").rig;
    outer = c;
    outer.plane_outward_margin_m = 0.0;
  });
  outer.T_track_l = sim.scenario().rig.T_v_b * sim.scenario().rig.T_b_l;
  REQUIRE(std::abs(outer.T_track_l.translation().y() - 1.2) < 0.05);
  const rr::RailExtractor outer_extractor(outer);
  Summary all_sum, outer_sum;
  double all_mean = 0.0, outer_mean = 0.0;
  for (double t = 1.0; t < 28.0; t += 0.5) {
    const FrameResult a = sim.movingFrame(t, true);
    const FrameResult b = sim.movingFrame(t, true, &outer_extractor);
    all_sum.add(a);
    outer_sum.add(b);
    if (a.det.found()) all_mean += a.cross_level_err_rad;
    if (b.det.found()) outer_mean += b.cross_level_err_rad;
  }
  all_sum.print("beside the track, all points");
  outer_sum.print("beside the track, outer halves");
  REQUIRE(all_sum.found >= 0.85 * all_sum.frames);
  REQUIRE(outer_sum.found >= 0.85 * outer_sum.frames);
  all_mean /= all_sum.found;
  outer_mean /= outer_sum.found;
  std::printf("[rail][sim] beside the track: mean cross-level error %.2f mrad (all points), %.2f mrad (outer halves)\n",
              1e3 * all_mean, 1e3 * outer_mean);
  // One frame's cross-level error scatters by ~3.5 mrad: the mean of ~50 frames by ~0.5 mrad.
  // Measured 2.77 mrad with all points (5 sigma from 0) and 0.34 mrad with the outer halves.
  CHECK(all_mean > 1.5e-3);
  CHECK(std::abs(outer_mean) < 1.0e-3);
}

TEST_CASE("rail plane on simulated raw (not deskewed) frames", "[rail][sim]") {
  // At up to 30 km/h the sensor moves <= 0.83 m in a frame along straight rails: the rail plane in
  // L barely changes; the same accuracy holds with the mid-frame pose as truth.
  const SimRail sim("sim-test-straight");
  Summary sum;
  for (double t = 1.0; t < 28.0; t += 1.0) sum.add(sim.movingFrame(t, false));
  sum.print("sim-test-straight (raw)");
  sum.checkConsistent();
  CHECK(sum.found >= 0.85 * sum.frames);
}

TEST_CASE("rail plane on simulated frames through a canted curve", "[rail][sim]") {
  // sim-test-curve at 50 km/h: straight, 80 m clothoid with the cant ramping to 120 mm, 400 m arc,
  // clothoid out, straight; a bridge at 330-370 m.
  const SimRail sim("sim-test-curve");
  Summary all, arc;
  for (double t = 0.5; t < 27.5; t += 0.5) {
    const FrameResult r = sim.movingFrame(t, true);
    printFrame(r);
    all.add(r);
    // Full cant under the vehicle and over the ~25 m it looks at.
    const auto& tr = sim.world().track();
    if (std::abs(tr.cant(r.chainage_m)) > 0.119 && std::abs(tr.cant(r.chainage_m + 25.0)) > 0.119) arc.add(r);
  }
  all.print("sim-test-curve (all, deskewed)");
  arc.print("sim-test-curve (full cant)");
  all.checkConsistent();
  CHECK(arc.bad == 0);
  CHECK(arc.frames >= 10);
  CHECK(all.found >= 0.8 * all.frames);
  CHECK(arc.found >= 0.8 * arc.frames);
}

TEST_CASE("rail plane at a simulated station turnout: good plane or refusal", "[rail][sim]") {
  // sim-test-straight: the Halt station's (128 m) loop rejoins the main line at 128 + 200 = 328 m
  // through a 40 m cosine turnout (siding 4.5 m to the right, from 288 m): the siding's left rail
  // runs across the right main rail and the four-foot in front of the sensor (scene probe: rail
  // heads at y = -2.0, -1.1, -0.3, +0.3 m at 305-320 m). Standing frames every 2 m with the
  // looked-at 12-25 m ahead sweeping 280-347 m, each at a different time so the pattern differs.
  const SimRail sim("sim-test-straight");
  Summary sum;
  int refused = 0, k = 0;
  for (double s = 268.0; s <= 322.0; s += 2.0, ++k) {
    const FrameResult r = sim.standingFrame(s, 0.1 * k);
    printFrame(r);
    sum.add(r);
    if (!r.det.found()) {
      ++refused;
      CHECK(r.det.status != rr::RailStatus::kTooFewPoints);
    }
  }
  sum.print("station turnout (standing)");
  std::printf("[rail][sim] turnout: %d refusals of %d frames\n", refused, sum.frames);
  CHECK(sum.bad == 0);
  CHECK(sum.found > 0);
}
