// The front end on simulated Livox-Horizon frames (sim/lidar_model.h): the scan-sequence
// assumption holds (consecutive slots are neighbours on the surface), features come out, and the
// along-track direction is the weakest one in a tunnel while an open line constrains it better.
// Frames are deskewed with the true trajectory, so this tests features and degeneracy, not the
// motion model (test_deskew.cc does that).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>

#include "raillomer/lidar/degeneracy.h"
#include "raillomer/lidar/features.h"
#include "raillomer/lidar/preprocess.h"
#include "raillomer/sim/lidar_model.h"
#include "raillomer/sim/scenario.h"
#include "raillomer/sim/scene.h"
#include "raillomer/sim/simulated_stream.h"
#include "raillomer_catch.h"

using namespace raillomer;
using namespace raillomer::lidar;

namespace {

struct SimFrame {
  PreprocessedFrame deskewed;  // in L(t_end)
  Eigen::Vector3d track_dir_l;  // unit direction of travel in L(t_end)
  double speed_mps = 0.0;
};

SimFrame simFrame(const std::string& preset, double t) {
  const sim::Scenario scenario = sim::loadScenario(sim::resolveScenarioPath(preset, sim::defaultConfigDir()));
  const sim::World world(scenario);
  const sim::Scene scene(world.track(), scenario.scene, scenario.seed);
  const sim::LidarModel lidar(scenario.rig.lidar, scenario.seed);
  const Eigen::Isometry3d T_b_l = scenario.rig.T_b_l;
  const auto T_w_l = [&](double tt) { return world.trajectory().imuPose(tt) * T_b_l; };
  const double s = world.trajectory().state(t).chainage_m;
  const io::LidarFrame raw = lidar.frame(t, scene.view(s - 300.0, s + 300.0), T_w_l);
  PreprocessedFrame pre = preprocess(raw, PreprocessConfig{});
  const double t_end = raw.t + raw.duration_s;
  const Eigen::Isometry3d T_lend_w = T_w_l(t_end).inverse();
  for (io::LidarPoint& p : pre.points) {
    const Eigen::Vector3d q = T_lend_w * (T_w_l(raw.t + p.time_offset_s) * Eigen::Vector3d(p.x, p.y, p.z));
    p.x = float(q.x());
    p.y = float(q.y());
    p.z = float(q.z());
  }
  SimFrame out;
  out.deskewed = std::move(pre);
  const Eigen::Vector3d v_w = world.trajectory().state(t_end).v_w;
  out.speed_mps = v_w.norm();
  out.track_dir_l = T_lend_w.linear() * v_w.normalized();
  return out;
}

// Plane features with PCA normals of the frame's points within 0.5 m (as test_degeneracy.cc).
Matrix6d planeInformation(const PreprocessedFrame& f, const FeatureSet& fs) {
  PoseInformation info;
  for (const auto& q : fs.planes_l) {
    const Eigen::Vector3d p = q.cast<double>();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    int n = 0;
    for (const auto& s : f.points) {
      const Eigen::Vector3d x(s.x, s.y, s.z);
      if ((x - p).squaredNorm() > 0.25) continue;
      mean += x;
      S += x * x.transpose();
      ++n;
    }
    if (n < 10) continue;
    mean /= n;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S / n - mean * mean.transpose());
    info.addPlanePoint(es.eigenvectors().col(0), Eigen::Matrix3d::Identity(), p);
  }
  return info.matrix();
}

// Relative information along the track: d^T H d / trace(H_tt), d = [track direction, 0].
}  // namespace

TEST_CASE("simulated Livox frames: consecutive firings of one laser are neighbours on the surface",
          "[lidar][features][sim]") {
  const SimFrame f = simFrame("sim-test-straight", 12.0);
  const auto& pts = f.deskewed.points;
  REQUIRE(pts.size() > 5000u);
  const FeatureConfig cfg;  // 6 interleaved lasers at 240,000 slots/s, as the simulator
  // Beam step between consecutive slots of the frame (different lasers) and between consecutive
  // firings of one laser (slot k and k + 6, slots recovered from the point times).
  std::vector<double> step_frame, step_line;
  std::vector<std::pair<std::uint64_t, std::size_t>> by_slot;
  for (std::size_t i = 0; i < pts.size(); ++i)
    by_slot.emplace_back(std::uint64_t(std::llround((f.deskewed.t + pts[i].time_offset_s) * cfg.slot_rate_hz)), i);
  std::sort(by_slot.begin(), by_slot.end());
  const auto angle = [&](std::size_t i, std::size_t j) {
    const Eigen::Vector3d a(pts[i].x, pts[i].y, pts[i].z), b(pts[j].x, pts[j].y, pts[j].z);
    return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / 3.14159265358979;
  };
  for (std::size_t m = 0; m + 1 < by_slot.size(); ++m) {
    if (by_slot[m + 1].first == by_slot[m].first + 1) step_frame.push_back(angle(by_slot[m].second, by_slot[m + 1].second));
    for (std::size_t q = m + 1; q < by_slot.size() && by_slot[q].first <= by_slot[m].first + 6; ++q)
      if (by_slot[q].first == by_slot[m].first + std::uint64_t(cfg.interleaved_lines))
        step_line.push_back(angle(by_slot[m].second, by_slot[q].second));
  }
  REQUIRE(step_frame.size() > 1000u);
  REQUIRE(step_line.size() > 1000u);
  std::sort(step_frame.begin(), step_frame.end());
  std::sort(step_line.begin(), step_line.end());
  const double line_p95 = step_line[step_line.size() * 95 / 100];
  char line[300];
  std::snprintf(line, sizeof line,
                "sim frame: %zu kept points; beam step between consecutive slots median %.3f deg, between "
                "consecutive firings of one laser median %.3f deg, 95th pct %.3f deg",
                pts.size(), step_frame[step_frame.size() / 2], step_line[step_line.size() / 2], line_p95);
  WARN(line);
  // Per laser the step is a fraction of a degree, so segments are cut by the scene, not the
  // pattern; across lasers it is tens of degrees (why the sequence is taken per laser).
  CHECK(line_p95 < cfg.max_neighbour_angle_deg);
  CHECK(step_frame[step_frame.size() / 2] > 10 * cfg.max_neighbour_angle_deg);
  const FeatureSet fs = extractFeatures(f.deskewed, cfg);
  std::snprintf(line, sizeof line, "sim-test-straight 12 s: %zu edges, %zu planes (%zu segments, %zu grazing)",
                fs.edges_l.size(), fs.planes_l.size(), fs.stats.segments, fs.stats.grazing);
  WARN(line);
  CHECK(fs.edges_l.size() > 10u);
  CHECK(fs.planes_l.size() > 100u);
  // Taking the frame order as one sequence (1 laser) cuts it at nearly every point.
  FeatureConfig wrong = cfg;
  wrong.interleaved_lines = 1;
  FeatureStats st;
  sequenceRoughness(f.deskewed, wrong, &st);
  CHECK(st.segments > pts.size() / 2);
}

TEST_CASE("simulated tunnel: along-track is the weakest direction of the LiDAR information",
          "[lidar][degeneracy][sim]") {
  // sim-test-tunnel at 15.8 s: mid-tunnel (chainage ~450 m of 300-600 m), 100 km/h.
  const SimFrame tun = simFrame("sim-test-tunnel", 15.8);
  const SimFrame open = simFrame("sim-test-straight", 12.0);
  const FeatureConfig fc;
  const Matrix6d H_tun = planeInformation(tun.deskewed, extractFeatures(tun.deskewed, fc));
  const Matrix6d H_open = planeInformation(open.deskewed, extractFeatures(open.deskewed, fc));
  const DegeneracyConfig dc;
  const DegeneracyReport r_tun = analyzeDegeneracy(H_tun, dc);
  const DegeneracyReport r_open = analyzeDegeneracy(H_open, dc);
  const double share_tun = translationInformationShare(H_tun, tun.track_dir_l);
  const double share_open = translationInformationShare(H_open, open.track_dir_l);
  Vector6d d_tun = Vector6d::Zero();
  d_tun.head<3>() = tun.track_dir_l;
  char line[300];
  std::snprintf(line, sizeof line,
                "tunnel: along-track share %.2e, weakest nu %.2e, degenerate %d, degenerate fraction of the track "
                "direction %.2f; open line: along-track share %.2e, weakest nu %.2e, degenerate %d",
                share_tun, r_tun.relative_eigenvalues[0], r_tun.num_degenerate, r_tun.degenerateFraction(d_tun),
                share_open, r_open.relative_eigenvalues[0], r_open.num_degenerate);
  WARN(line);
  // The weakest direction in the tunnel is (mostly) translation along the track: |cos| > 0.9
  // (the arch is not a perfect cylinder: cable brackets, lamps and the track bed tilt it).
  CHECK(std::fabs(r_tun.eigenvectors.col(0).head<3>().dot(tun.track_dir_l)) > 0.9);
  // It is flagged, and the track direction lies in the flagged subspace; the open line (masts,
  // sleepers, clutter facing the track) is not degenerate and gives the track direction an order
  // of magnitude more of its information.
  CHECK(r_tun.isDegenerate());
  CHECK(r_tun.degenerateFraction(d_tun) > 0.9);
  CHECK_FALSE(r_open.isDegenerate());
  CHECK(share_open > 10 * share_tun);
}
