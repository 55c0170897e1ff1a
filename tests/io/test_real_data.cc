// Readers of real recordings (../shared/data, see each folder's SOURCE.md): row counts, time
// order, plausible coordinates and distances, and consistency between files.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "data_path.h"
#include "raillomer/io/geodesy.h"
#include "raillomer/io/real_data.h"
#include "raillomer_catch.h"

using namespace raillomer;

namespace {
double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}
}  // namespace

TEST_CASE("KITTI converted GPS: 470 rows at 1 Hz over a 3708 m drive", "[io][data]") {
  const auto gps = io::readKittiGpsConverted(test::dataPath("gtsam_kitti_imu_gps/KittiGps_converted.txt"));
  REQUIRE(gps.size() == 470);  // SOURCE.md: 470 data rows
  // SOURCE.md: time 46534.478 to 47005.345 s of day (values quoted to 1 ms).
  CHECK(gps.front().t == Approx(46534.478).margin(1e-3));
  CHECK(gps.back().t == Approx(47005.345).margin(1e-3));
  std::vector<double> dt;
  double path_m = 0.0, min_z = 1e9, max_z = -1e9;
  for (std::size_t i = 1; i < gps.size(); ++i) {
    dt.push_back(gps[i].t - gps[i - 1].t);
    REQUIRE(dt.back() > 0);
    path_m += (gps[i].p_enu_m - gps[i - 1].p_enu_m).norm();
  }
  for (const auto& p : gps) {
    min_z = std::min(min_z, p.p_enu_m.z());
    max_z = std::max(max_z, p.p_enu_m.z());
  }
  // SOURCE.md: median dt 0.99989 s, one gap of 2.91 s between the first and second rows.
  CHECK(median(dt) == Approx(0.99989).margin(1e-4));
  CHECK(dt.front() == Approx(2.91).margin(0.01));
  CHECK(std::count_if(dt.begin(), dt.end(), [](double d) { return d > 1.5; }) == 1);
  // SOURCE.md: path length 3708 m; Z from -1.9 to 0.65 m (quoted to 1 m / 0.05 m).
  CHECK(path_m == Approx(3708.0).margin(1.0));
  CHECK(min_z == Approx(-1.9).margin(0.05));
  CHECK(max_z == Approx(0.65).margin(0.05));
  // First sample (-6.83, -11.87, 0.04) as quoted, to the 0.01 m shown.
  CHECK(gps.front().p_enu_m.x() == Approx(-6.83).margin(0.01));
  CHECK(gps.front().p_enu_m.y() == Approx(-11.87).margin(0.01));
  // A car at 1 Hz: no step above 30 m/s * 2.91 s; catches column mix-ups (Z into X etc.).
  for (std::size_t i = 1; i < gps.size(); ++i)
    CHECK((gps[i].p_enu_m - gps[i - 1].p_enu_m).norm() / dt[i - 1] < 30.0);
}

TEST_CASE("smartLoc RTK ground truth: 1375 ECEF points at Potsdamer Platz, 1552 m", "[io][data]") {
  const auto gt = io::readSmartLocGroundTruth(
      test::dataPath("smartloc_berlin_potsdamer_platz/Berlin_Potsdamer_Platz_RTK_GT.txt"));
  REQUIRE(gt.size() == 1375);  // SOURCE.md: 1375 epochs
  CHECK(gt.front().t == 0.0);
  CHECK(gt.back().t == Approx(283.4).margin(0.05));  // SOURCE.md: t = 0 to 283.4 s
  const io::Geodetic g0 = io::ecefToGeodetic(gt.front().p_ecef_m);
  // Potsdamer Platz, Berlin is at about 52.509 N, 13.376 E; 0.01 deg is ~1 km.
  CHECK(g0.lat_deg == Approx(52.505).margin(0.01));
  CHECK(g0.lon_deg == Approx(13.374).margin(0.01));
  // Berlin ellipsoidal heights are ~35 m (terrain) + 40 m (geoid): allow 0-150 m.
  CHECK(g0.height_m > 0.0);
  CHECK(g0.height_m < 150.0);
  const io::LocalEnu enu(g0);
  double path_m = 0.0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  Eigen::Vector3d prev = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < gt.size(); ++i) {
    const Eigen::Vector3d p = enu.toEnu(io::ecefToGeodetic(gt[i].p_ecef_m));
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    if (i > 0) path_m += (p - prev).norm();
    prev = p;
  }
  CHECK(path_m == Approx(1552.0).margin(1.0));  // SOURCE.md: 1552 m
  // SOURCE.md: extent about 260 m x 540 m (the order of east/north not stated: accept either).
  const double a = hi.x() - lo.x(), b = hi.y() - lo.y();
  CHECK(std::min(a, b) == Approx(260.0).margin(10.0));
  CHECK(std::max(a, b) == Approx(540.0).margin(10.0));
  CHECK(hi.z() - lo.z() < 30.0);  // a car in a flat city centre
}

TEST_CASE("smartLoc input: odometry and pseudoranges share the ground-truth epochs and agree with it",
          "[io][data]") {
  const std::string dir = "smartloc_berlin_potsdamer_platz/";
  const auto gt = io::readSmartLocGroundTruth(test::dataPath(dir + "Berlin_Potsdamer_Platz_RTK_GT.txt"));
  const auto in = io::readSmartLocInput(test::dataPath(dir + "Berlin_Potsdamer_Platz_RTK_Input.txt"));
  REQUIRE(in.odometry.size() == 1375);      // SOURCE.md
  REQUIRE(in.pseudoranges.size() == 20084);  // SOURCE.md
  std::map<double, Eigen::Vector3d> gt_at;
  for (const auto& p : gt) gt_at[p.t] = p.p_ecef_m;
  // Same epochs: every odometry time is a ground-truth time, in the same order.
  for (std::size_t i = 0; i < gt.size(); ++i) REQUIRE(in.odometry[i].t == gt[i].t);
  double max_vx = 0, min_wz = 0, max_wz = 0, odo_dist = 0;
  for (std::size_t i = 0; i < in.odometry.size(); ++i) {
    const auto& o = in.odometry[i];
    CHECK(o.v_vehicle_m_s.y() == 0.0);  // SOURCE.md: vy, vz, wx, wy always 0
    CHECK(o.v_vehicle_m_s.z() == 0.0);
    CHECK(o.w_vehicle_rad_s.head<2>().isZero(0.0));
    CHECK(o.var_v_m2_s2.x() == 0.0025);  // SOURCE.md: constant covariances
    CHECK(o.var_w_rad2_s2.z() == 4e-6);
    max_vx = std::max(max_vx, o.v_vehicle_m_s.x());
    min_wz = std::min(min_wz, o.w_vehicle_rad_s.z());
    max_wz = std::max(max_wz, o.w_vehicle_rad_s.z());
    if (i + 1 < in.odometry.size()) odo_dist += o.v_vehicle_m_s.x() * (in.odometry[i + 1].t - o.t);
  }
  CHECK(max_vx == Approx(9.84).margin(0.01));  // SOURCE.md: vx 0-9.84 m/s
  CHECK(min_wz == Approx(-0.61).margin(0.01));  // SOURCE.md: wz -0.61 to +0.56 rad/s
  CHECK(max_wz == Approx(0.56).margin(0.01));
  // Integrated wheel speed vs the 1552 m RTK path: a car's wheel odometer is within ~1 %
  // (tyre radius); the rectangle rule at 5 Hz adds far less.
  CHECK(odo_dist == Approx(1552.0).epsilon(0.01));

  std::set<double> epochs;
  std::map<int, int> per_system;
  // Pseudorange minus geometric range = receiver clock (common per epoch and system) + errors:
  // the spread about the per-epoch, per-system median measures multipath/NLOS (tens of metres
  // in this urban canyon) and would be thousands of km if a column were misread.
  std::map<std::pair<double, int>, std::vector<double>> offsets;
  for (const auto& p : in.pseudoranges) {
    epochs.insert(p.t);
    ++per_system[p.system];
    CHECK(p.var_m2 == 25.0);  // SOURCE.md: always 25
    const double r_sat = p.p_sat_ecef_m.norm();
    CHECK(r_sat > 2.5e7);  // GPS/GLONASS orbit radii are 25.5e6-26.6e6 m
    CHECK(r_sat < 2.7e7);
    REQUIRE(gt_at.count(p.t) == 1);
    offsets[{p.t, p.system}].push_back(p.range_m - (p.p_sat_ecef_m - gt_at[p.t]).norm());
  }
  CHECK(epochs.size() == 1375);  // SOURCE.md: the same 1375 epochs
  CHECK(per_system.size() == 2);  // GPS (1) and GLONASS (4) only
  CHECK(per_system[1] + per_system[4] == 20084);
  CHECK(static_cast<double>(in.pseudoranges.size()) / 1375.0 == Approx(14.6).margin(0.05));  // SOURCE.md
  std::vector<double> spread;
  for (auto& [key, v] : offsets) {
    const double m = median(v);
    for (double x : v) spread.push_back(std::fabs(x - m));
  }
  // Measured: median 14 m. 30 m bounds urban multipath; a parse error gives > 1e5 m.
  CHECK(median(spread) < 30.0);
}
