#include "raillomer/sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "yaml_reader.h"

#ifndef RAILLOMER_CONFIG_DIR
#define RAILLOMER_CONFIG_DIR "config"
#endif

namespace raillomer::sim {
namespace {
using detail::YamlMap;
using detail::YamlValue;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kMicroG = 9.80665e-6;  // m/s^2 per micro-g
constexpr double kInf = std::numeric_limits<double>::infinity();
// Range limits for the line (railway design values with margin; see the preset files).
constexpr double kMinRadiusM = 150.0;     // tightest curves of sidings/general lines ~ 200-300 m
constexpr double kMaxCantMm = 200.0;      // cant is limited to ~150-180 mm on real lines
constexpr double kMaxGradePermille = 40.0;  // steepest adhesion mainlines ~ 35-40 per mille

Eigen::Isometry3d readTransform(const YamlMap& m) {
  const Eigen::Vector3d t = m.get("translation_m").asVector3("metres");
  const Eigen::Vector3d rpy = m.get("rpy_deg").asVector3("degrees, roll pitch yaw (R = Rz Ry Rx)");
  m.finish();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(rpy.z() * kDegToRad, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy.y() * kDegToRad, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x() * kDegToRad, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = t;
  return T;
}

WheelSlipConfig readSlip(const YamlMap& m) {
  WheelSlipConfig c;
  c.traction_bursts_per_min = m.getDouble("traction_bursts_per_min", 0.0, 60.0, "bursts per minute");
  c.braking_bursts_per_min = m.getDouble("braking_bursts_per_min", 0.0, 60.0, "bursts per minute");
  c.min_accel_mps2 = m.getDouble("min_accel_mps2", 0.0, 5.0, "m/s^2");
  c.duration_min_s = m.getDouble("duration_min_s", 0.01, 60.0, "s");
  c.duration_max_s = m.getDouble("duration_max_s", c.duration_min_s, 60.0, "s, >= duration_min_s");
  c.slip_min = m.getDouble("slip_min", 0.0, 2.0, "relative excess speed");
  c.slip_max = m.getDouble("slip_max", c.slip_min, 2.0, "relative excess speed, >= slip_min");
  c.slide_min = m.getDouble("slide_min", 0.0, 1.0, "relative speed deficit");
  c.slide_max = m.getDouble("slide_max", c.slide_min, 1.0, "relative speed deficit, >= slide_min");
  m.finish();
  return c;
}

StreamTiming readTiming(const YamlMap& m) {
  StreamTiming t;
  t.clock_offset_s = m.getDouble("clock_offset_s", -1.0, 1.0, "seconds (stamp minus true time)");
  const YamlMap d = m.getMap("dropout");
  for (const YamlValue& iv : d.get("intervals_s").asSequence()) {
    if (!iv.isSequence() || iv.node().size() != 2) iv.fail("a pair [begin_s, end_s]");
    const std::vector<YamlValue> pair = iv.asSequence();
    const double a = pair[0].asDouble(0.0, 1e7, "seconds");
    const double b = pair[1].asDouble(a, 1e7, "seconds, >= the begin");
    t.dropout_intervals_s.emplace_back(a, b);
  }
  t.dropout_rate_per_s = d.getDouble("rate_per_s", 0.0, 10.0, "gaps per second");
  t.dropout_mean_length_s = d.getDouble("mean_length_s", 0.0, 600.0, "seconds");
  d.finish();
  m.finish();
  return t;
}

void checkDivides(const YamlMap& m, const std::string& key, double imu_rate, double rate) {
  const double ratio = imu_rate / rate;
  if (std::abs(ratio - std::round(ratio)) > 1e-9) {
    m.get(key).fail("a rate that divides the IMU rate (" + std::to_string(imu_rate) +
                    " Hz) exactly: all sensors are sampled on the IMU clock ticks");
  }
}

std::vector<ChainageInterval> readIntervals(const YamlValue& v, double line_length_m) {
  std::vector<ChainageInterval> out;
  for (const YamlValue& e : v.asSequence()) {
    const YamlMap m = e.asMap();
    ChainageInterval c;
    c.name = m.getString("name");
    c.from_m = m.getDouble("from_m", 0.0, line_length_m, "chainage in m on the line");
    c.to_m = m.getDouble("to_m", c.from_m, line_length_m, "chainage in m on the line, >= from_m");
    m.finish();
    out.push_back(c);
  }
  return out;
}

TrackConfig readLine(const YamlMap& m) {
  TrackConfig c;
  const YamlMap start = m.getMap("start");
  c.start_w.x() = start.getDouble("east_m", -1e6, 1e6, "metres in W");
  c.start_w.y() = start.getDouble("north_m", -1e6, 1e6, "metres in W");
  c.start_w.z() = start.getDouble("up_m", -1e4, 1e4, "metres in W");
  c.start_heading_rad = start.getDouble("heading_deg", -360.0, 360.0, "degrees from east, counter-clockwise") * kDegToRad;
  start.finish();
  c.gauge_m = m.getDouble("gauge_m", 0.6, 2.0, "metres (standard gauge 1.435)");
  c.rail_head_distance_m = m.getDouble("rail_head_distance_m", c.gauge_m, 2.2, "metres, >= gauge_m");
  const YamlValue horizontal = m.get("horizontal");
  const std::vector<YamlValue> elements = horizontal.asSequence();
  if (elements.empty()) horizontal.fail("a non-empty list of straight/curve elements");
  for (const YamlValue& ev : elements) {
    const YamlMap em = ev.asMap();
    const std::string kind = em.soleKey();
    HorizontalElement e;
    if (kind == "straight") {
      const YamlMap sm = em.getMap("straight");
      e.kind = HorizontalElement::Kind::kStraight;
      e.length_m = sm.getDouble("length_m", 0.1, 1e6, "metres");
      sm.finish();
    } else if (kind == "curve") {
      const YamlMap cm = em.getMap("curve");
      e.kind = HorizontalElement::Kind::kCurve;
      e.radius_m = cm.getDouble("radius_m", kMinRadiusM, 1e5, "metres");
      e.direction = cm.getEnum("direction", {"left", "right"}) == "left" ? 1 : -1;
      e.length_m = cm.getDouble("length_m", 0.1, 1e6, "metres of circular arc");
      e.cant_m = cm.getDouble("cant_mm", 0.0, kMaxCantMm, "millimetres") * 1e-3;
      e.transition_in_m = cm.getDouble("transition_in_m", 0.0, 2000.0, "metres of clothoid (0: none)");
      e.transition_out_m = cm.getDouble("transition_out_m", 0.0, 2000.0, "metres of clothoid (0: none)");
      cm.finish();
    } else {
      em.get(kind).fail("an element 'straight' or 'curve' (key '" + kind + "' is not one)");
    }
    em.finish();
    c.horizontal.push_back(e);
  }
  double line_length_m = 0.0;
  for (const HorizontalElement& e : c.horizontal) line_length_m += e.length_m + e.transition_in_m + e.transition_out_m;
  const YamlMap vm = m.getMap("vertical");
  c.start_grade = vm.getDouble("start_grade_permille", -kMaxGradePermille, kMaxGradePermille, "per mille") * 1e-3;
  double previous_end = -kInf;
  for (const YamlValue& gv : vm.get("changes").asSequence()) {
    const YamlMap gm = gv.asMap();
    GradeChange g;
    g.at_m = gm.getDouble("at_m", -1e7, 1e7, "chainage in m");
    g.grade = gm.getDouble("grade_permille", -kMaxGradePermille, kMaxGradePermille, "per mille") * 1e-3;
    g.curve_length_m = gm.getDouble("curve_length_m", 1.0, 1e4, "metres of parabolic vertical curve");
    if (g.at_m - 0.5 * g.curve_length_m < previous_end) {
      gm.get("at_m").fail("a chainage after the previous vertical curve (curves must not overlap)");
    }
    previous_end = g.at_m + 0.5 * g.curve_length_m;
    gm.finish();
    c.grade_changes.push_back(g);
  }
  vm.finish();
  for (const YamlValue& sv : m.get("stations").asSequence()) {
    const YamlMap sm = sv.asMap();
    Station st;
    st.name = sm.getString("name");
    st.at_m = sm.getDouble("at_m", 0.0, line_length_m, "chainage in m on the line");
    sm.finish();
    c.stations.push_back(st);
  }
  c.tunnels = readIntervals(m.get("tunnels"), line_length_m);
  c.bridges = readIntervals(m.get("bridges"), line_length_m);
  const YamlMap im = m.getMap("irregularity");
  c.irregularity.vertical_rms_m = im.getDouble("vertical_rms_mm", 0.0, 20.0, "millimetres") * 1e-3;
  c.irregularity.lateral_rms_m = im.getDouble("lateral_rms_mm", 0.0, 20.0, "millimetres") * 1e-3;
  c.irregularity.cross_level_rms_m = im.getDouble("cross_level_rms_mm", 0.0, 20.0, "millimetres") * 1e-3;
  c.irregularity.wavelength_min_m = im.getDouble("wavelength_min_m", 1.0, 500.0, "metres");
  c.irregularity.wavelength_max_m =
      im.getDouble("wavelength_max_m", c.irregularity.wavelength_min_m, 1000.0, "metres, >= wavelength_min_m");
  c.irregularity.components = im.getInt("components", 1, 32, "sinusoids per channel");
  im.finish();
  const YamlMap jm = m.getMap("rail_joints");
  c.joints.enabled = jm.getBool("enabled");
  c.joints.spacing_m = jm.getDouble("spacing_m", 5.0, 1000.0, "metres");
  c.joints.dip_m = jm.getDouble("dip_mm", 0.0, 10.0, "millimetres") * 1e-3;
  c.joints.width_m = jm.getDouble("width_m", 0.05, 5.0, "metres");
  jm.finish();
  m.finish();
  return c;
}

RunConfig readRun(const YamlMap& m, const TrackConfig& track) {
  RunConfig r;
  r.backward = m.getEnum("direction", {"forward", "backward"}) == "backward";
  r.start_m = m.getDouble("start_m", -1e7, 1e7, "chainage in m");
  r.start_speed_mps = m.getDouble("start_speed_kmh", 0.0, 400.0, "km/h") / 3.6;
  const YamlValue phases = m.get("phases");
  const std::vector<YamlValue> list = phases.asSequence();
  if (list.empty()) phases.fail("a non-empty list of phases");
  for (const YamlValue& pv : list) {
    const YamlMap pm = pv.asMap();
    const std::string kind = pm.soleKey();
    SpeedPhase p;
    if (kind == "change_speed") {
      const YamlMap x = pm.getMap(kind);
      p.kind = SpeedPhase::Kind::kChangeSpeed;
      p.speed_mps = x.getDouble("to_kmh", 0.0, 400.0, "km/h") / 3.6;
      p.rate_mps2 = x.getDouble("rate_mps2", 0.01, 3.0, "m/s^2 (peak acceleration or deceleration)");
      x.finish();
    } else if (kind == "cruise") {
      const YamlMap x = pm.getMap(kind);
      if (x.has("distance_m") == x.has("duration_s")) x.fail("give exactly one of distance_m or duration_s");
      if (x.has("distance_m")) {
        p.kind = SpeedPhase::Kind::kCruiseDistance;
        p.distance_m = x.getDouble("distance_m", 0.0, 1e7, "metres");
      } else {
        p.kind = SpeedPhase::Kind::kCruiseDuration;
        p.duration_s = x.getDouble("duration_s", 0.0, 1e6, "seconds");
      }
      x.finish();
    } else if (kind == "dwell") {
      const YamlMap x = pm.getMap(kind);
      p.kind = SpeedPhase::Kind::kDwell;
      p.duration_s = x.getDouble("duration_s", 0.0, 1e6, "seconds");
      x.finish();
    } else if (kind == "stop_at") {
      const YamlMap x = pm.getMap(kind);
      p.kind = SpeedPhase::Kind::kStopAt;
      if (x.has("station") == x.has("at_m")) x.fail("give exactly one of station or at_m");
      if (x.has("station")) {
        const YamlValue sv = x.get("station");
        p.label = sv.asString();
        bool found = false;
        for (const Station& st : track.stations) {
          if (st.name == p.label) {
            p.stop_at_m = st.at_m;
            found = true;
          }
        }
        if (!found) sv.fail("the name of a station in line.stations");
      } else {
        p.stop_at_m = x.getDouble("at_m", -1e7, 1e7, "chainage in m");
        p.label = "chainage " + std::to_string(p.stop_at_m) + " m";
      }
      p.rate_mps2 = x.getDouble("rate_mps2", 0.01, 3.0, "m/s^2 (peak deceleration)");
      x.finish();
    } else {
      pm.get(kind).fail("a phase change_speed | cruise | dwell | stop_at");
    }
    pm.finish();
    r.phases.push_back(p);
  }
  m.finish();
  // Build the profile here so that impossible phases are reported at their line.
  try {
    SpeedProfile profile(r);
    (void)profile;
  } catch (const SpeedProfileError& e) {
    list[std::min(e.phaseIndex(), list.size() - 1)].failMessage(std::string("impossible phase: ") + e.what());
  }
  return r;
}

SceneConfig readScene(const YamlMap& m) {
  SceneConfig c;
  c.line_class = m.getEnum("line_class", {"high_speed", "general"}) == "high_speed"
                     ? SceneConfig::LineClass::kHighSpeed
                     : SceneConfig::LineClass::kGeneral;
  c.sleeper_spacing_m = m.getDouble("sleeper_spacing_m", 0.4, 1.0, "metres between sleeper centres");
  c.mast_spacing_m = m.getDouble("mast_spacing_m", 10.0, 200.0, "metres between catenary masts");
  c.contact_wire_height_m = m.getDouble("contact_wire_height_m", 4.5, 7.0, "metres above top of rail");
  const YamlMap t = m.getMap("tunnel");
  c.tunnel_clear_area_m2 = t.getDouble("clear_area_m2", 25.0, 200.0, "square metres of clear cross-section");
  c.tunnel_bracket_spacing_m = t.getDouble("bracket_spacing_m", 0.3, 50.0, "metres between cable brackets");
  c.tunnel_lamp_spacing_m = t.getDouble("lamp_spacing_m", 2.0, 500.0, "metres between lamps");
  t.finish();
  const YamlMap s = m.getMap("stations");
  c.station_half_length_m = s.getDouble("half_length_m", 20.0, 2000.0, "metres either side of the station");
  c.platform_height_m = s.getDouble("platform_height_m", 0.2, 1.5, "metres above top of rail");
  c.platform_offset_m = s.getDouble("platform_offset_m", 1.5, 3.0, "metres from the centreline to the edge");
  c.turnout_offset_m = s.getDouble("turnout_offset_m", 0.0, 2000.0, "metres from the station to the turnout toe");
  s.finish();
  const YamlMap cl = m.getMap("clutter");
  c.town_radius_m = cl.getDouble("town_radius_m", 0.0, 1e5, "metres of chainage around a station");
  c.clutter_town_per_100m = cl.getDouble("town_per_100m", 0.0, 100.0, "objects per 100 m per side");
  c.clutter_country_per_100m = cl.getDouble("country_per_100m", 0.0, 100.0, "objects per 100 m per side");
  c.clutter_min_offset_m = cl.getDouble("min_offset_m", 4.0, 500.0, "metres from the centreline");
  c.clutter_max_offset_m =
      cl.getDouble("max_offset_m", c.clutter_min_offset_m, 500.0, "metres from the centreline, >= min_offset_m");
  cl.finish();
  m.finish();
  return c;
}

}  // namespace

RigConfig loadRig(const std::string& file) {
  const YamlMap root = detail::loadYamlFile(file);
  RigConfig rig;
  rig.file = file;
  rig.name = root.getString("name");
  rig.gravity_mps2 = root.getDouble("gravity_mps2", 9.7, 9.9, "m/s^2");
  const YamlMap mount = root.getMap("mounting");
  rig.T_v_b = readTransform(mount.getMap("T_v_b"));
  rig.T_b_o = readTransform(mount.getMap("T_b_o"));
  rig.p_b_ant = mount.get("p_b_ant_m").asVector3("metres in B");
  rig.T_b_l = readTransform(mount.getMap("T_b_l"));
  rig.T_b_c = readTransform(mount.getMap("T_b_c"));
  mount.finish();

  const YamlMap imu = root.getMap("imu");
  rig.imu.rate_hz = imu.getDouble("rate_hz", 50.0, 2000.0, "Hz");
  rig.imu.gyro_noise_density = imu.getDouble("gyro_noise_density_deg_s_rthz", 0.0, 1.0, "deg/s/sqrt(Hz)") * kDegToRad;
  rig.imu.accel_noise_density = imu.getDouble("accel_noise_density_ug_rthz", 0.0, 1e5, "ug/sqrt(Hz)") * kMicroG;
  rig.imu.gyro_bias_random_walk =
      imu.getDouble("gyro_bias_random_walk_deg_h_rts", 0.0, 100.0, "deg/h/sqrt(s)") * kDegToRad / 3600.0;
  rig.imu.accel_bias_random_walk = imu.getDouble("accel_bias_random_walk_ug_rts", 0.0, 1e4, "ug/sqrt(s)") * kMicroG;
  rig.imu.gyro_bias_initial_sigma =
      imu.getDouble("gyro_bias_initial_sigma_deg_h", 0.0, 1e4, "deg/h") * kDegToRad / 3600.0;
  rig.imu.accel_bias_initial_sigma = imu.getDouble("accel_bias_initial_sigma_ug", 0.0, 1e5, "ug") * kMicroG;
  imu.finish();

  const YamlMap odo = root.getMap("odometer");
  rig.odometer.rate_hz = odo.getDouble("rate_hz", 1.0, rig.imu.rate_hz, "Hz, <= the IMU rate");
  checkDivides(odo, "rate_hz", rig.imu.rate_hz, rig.odometer.rate_hz);
  rig.odometer.speed_noise_mps = odo.getDouble("speed_noise_mps", 0.0, 5.0, "m/s");
  rig.odometer.quantization_mps = odo.getDouble("quantization_mps", 0.0, 1.0, "m/s");
  rig.odometer.scale_mean = odo.getDouble("scale_mean", 0.8, 1.2, "dimensionless (c * measured = true)");
  rig.odometer.scale_sigma = odo.getDouble("scale_sigma", 0.0, 0.1, "dimensionless");
  rig.odometer.scale_correlation_time_s = odo.getDouble("scale_correlation_time_s", 1.0, 1e7, "seconds");
  const YamlMap slip = odo.getMap("slip");
  rig.odometer.slip_summer = readSlip(slip.getMap("summer"));
  rig.odometer.slip_winter = readSlip(slip.getMap("winter"));
  slip.finish();
  odo.finish();

  const YamlMap g = root.getMap("gnss");
  rig.gnss.rate_hz = g.getDouble("rate_hz", 0.1, 20.0, "Hz");
  checkDivides(g, "rate_hz", rig.imu.rate_hz, rig.gnss.rate_hz);
  rig.gnss.horizontal_sigma_m = g.getDouble("horizontal_sigma_m", 0.0, 100.0, "metres per axis");
  rig.gnss.vertical_sigma_m = g.getDouble("vertical_sigma_m", 0.0, 200.0, "metres");
  rig.gnss.correlation_time_s = g.getDouble("correlation_time_s", 0.01, 1e5, "seconds");
  rig.gnss.reported_sigma_scale = g.getDouble("reported_sigma_scale", 0.01, 100.0, "reported / true sigma");
  const YamlMap opt = g.getMap("optimistic");
  rig.gnss.optimistic_episodes_per_min = opt.getDouble("episodes_per_min", 0.0, 60.0, "episodes per minute");
  rig.gnss.optimistic_duration_s = opt.getDouble("duration_s", 0.0, 3600.0, "seconds");
  rig.gnss.optimistic_factor = opt.getDouble("factor", 0.01, 1.0, "reported sigma multiplier");
  opt.finish();
  const YamlMap out = g.getMap("outliers");
  rig.gnss.outlier_probability = out.getDouble("probability", 0.0, 1.0, "per fix");
  rig.gnss.outlier_min_m = out.getDouble("min_m", 0.0, 1e4, "metres");
  rig.gnss.outlier_max_m = out.getDouble("max_m", rig.gnss.outlier_min_m, 1e4, "metres, >= min_m");
  out.finish();
  const YamlMap portal = g.getMap("portal");
  rig.gnss.portal_zone_m = portal.getDouble("zone_m", 0.0, 5000.0, "metres");
  rig.gnss.portal_sigma_factor = portal.getDouble("sigma_factor", 1.0, 100.0, "error multiplier");
  rig.gnss.portal_outlier_probability = portal.getDouble("outlier_probability", 0.0, 1.0, "per fix");
  portal.finish();
  g.finish();

  const YamlMap l = root.getMap("lidar");
  rig.lidar.rate_hz = l.getDouble("rate_hz", 1.0, 50.0, "frames per second");
  checkDivides(l, "rate_hz", rig.imu.rate_hz, rig.lidar.rate_hz);
  rig.lidar.points_per_second = l.getDouble("points_per_second", 1000.0, 5e6, "point slots per second");
  rig.lidar.fov_horizontal_deg = l.getDouble("fov_horizontal_deg", 1.0, 180.0, "degrees");
  rig.lidar.fov_vertical_deg = l.getDouble("fov_vertical_deg", 1.0, 90.0, "degrees");
  rig.lidar.range_noise_m = l.getDouble("range_noise_m", 0.0, 1.0, "metres, 1-sigma");
  rig.lidar.angular_noise_deg = l.getDouble("angular_noise_deg", 0.0, 1.0, "degrees, 1-sigma per axis");
  rig.lidar.min_range_m = l.getDouble("min_range_m", 0.0, 10.0, "metres");
  rig.lidar.max_range_10pct_m = l.getDouble("max_range_10pct_m", 1.0, 1000.0, "metres at 10 % reflectivity");
  rig.lidar.max_range_cap_m =
      l.getDouble("max_range_cap_m", rig.lidar.min_range_m, 2000.0, "metres, >= min_range_m");
  l.finish();

  const YamlMap c = root.getMap("camera");
  rig.camera.rate_hz = c.getDouble("rate_hz", 1.0, 60.0, "frames per second");
  checkDivides(c, "rate_hz", rig.imu.rate_hz, rig.camera.rate_hz);
  CameraIntrinsics& in = rig.camera.intrinsics;
  in.width = c.getInt("width_px", 16, 8192, "pixels");
  in.height = c.getInt("height_px", 16, 8192, "pixels");
  in.fx = c.getDouble("fx_px", 1.0, 1e5, "pixels");
  in.fy = c.getDouble("fy_px", 1.0, 1e5, "pixels");
  in.cx = c.getDouble("cx_px", 0.0, in.width, "pixels, inside the image");
  in.cy = c.getDouble("cy_px", 0.0, in.height, "pixels, inside the image");
  const YamlValue dist = c.get("distortion_k1_k2_p1_p2");
  const std::vector<YamlValue> dv = dist.asSequence();
  if (dv.size() != 4) dist.fail("4 radial-tangential coefficients [k1, k2, p1, p2] (OpenCV order)");
  in.k1 = dv[0].asDouble(-2.0, 2.0, "k1");
  in.k2 = dv[1].asDouble(-2.0, 2.0, "k2");
  in.p1 = dv[2].asDouble(-0.1, 0.1, "p1");
  in.p2 = dv[3].asDouble(-0.1, 0.1, "p2");
  rig.camera.exposure_s = c.getDouble("exposure_day_s", 1e-5, 0.1, "seconds");
  rig.camera.night_exposure_s = c.getDouble("exposure_night_s", 1e-5, 0.1, "seconds");
  if (1.0 / rig.camera.rate_hz < std::max(rig.camera.exposure_s, rig.camera.night_exposure_s))
    c.get("rate_hz").fail("a frame period longer than the exposure times");
  rig.camera.motion_blur = c.getBool("motion_blur");
  rig.camera.blur_samples = c.getInt("blur_samples", 1, 64, "renders averaged over the exposure");
  rig.camera.noise_sigma_day = c.getDouble("noise_sigma_day", 0.0, 64.0, "gray levels, 1-sigma");
  rig.camera.noise_sigma_night = c.getDouble("noise_sigma_night", 0.0, 64.0, "gray levels, 1-sigma");
  rig.camera.headlight_range_m = c.getDouble("headlight_range_m", 1.0, 1000.0, "metres");
  rig.camera.max_render_range_m = c.getDouble("max_render_range_m", 10.0, 5000.0, "metres");
  c.finish();
  root.finish();
  return rig;
}

Scenario loadScenario(const std::string& file) {
  const YamlMap root = detail::loadYamlFile(file);
  Scenario sc;
  sc.file = file;
  sc.name = root.getString("name");
  const YamlValue seed = root.get("seed");
  sc.seed = static_cast<unsigned long long>(seed.asInt(0, std::numeric_limits<int>::max(), "random seed"));
  const YamlMap origin = root.getMap("origin");
  sc.origin.lat_deg = origin.getDouble("lat_deg", -89.0, 89.0, "degrees WGS84");
  sc.origin.lon_deg = origin.getDouble("lon_deg", -180.0, 180.0, "degrees WGS84");
  sc.origin.height_m = origin.getDouble("height_m", -500.0, 9000.0, "metres above the ellipsoid");
  origin.finish();
  const YamlValue rig_value = root.get("rig");
  std::filesystem::path rig_path(rig_value.asString());
  if (rig_path.is_relative()) rig_path = std::filesystem::path(file).parent_path() / rig_path;
  if (!std::filesystem::exists(rig_path)) rig_value.fail("a rig file path (relative to this file) that exists");
  sc.rig = loadRig(rig_path.lexically_normal().string());
  const YamlMap cond = root.getMap("conditions");
  sc.night = cond.getEnum("time_of_day", {"day", "night"}) == "night";
  sc.winter = cond.getEnum("season", {"summer", "winter"}) == "winter";
  cond.finish();
  const YamlValue line_value = root.get("line");
  sc.track = readLine(line_value.asMap());
  try {
    Track check(sc.track, sc.seed);
    (void)check;
  } catch (const std::invalid_argument& e) {
    line_value.failMessage(std::string("inconsistent line: ") + e.what());
  }
  const YamlMap susp = root.getMap("suspension");
  sc.suspension.bounce_m = susp.getDouble("bounce_mm", 0.0, 50.0, "millimetres") * 1e-3;
  sc.suspension.sway_m = susp.getDouble("sway_mm", 0.0, 50.0, "millimetres") * 1e-3;
  sc.suspension.roll_rad = susp.getDouble("roll_mrad", 0.0, 50.0, "milliradians") * 1e-3;
  sc.suspension.pitch_rad = susp.getDouble("pitch_mrad", 0.0, 50.0, "milliradians") * 1e-3;
  sc.suspension.wavelength_m = susp.getDouble("wavelength_m", 1.0, 1000.0, "metres");
  sc.suspension.bogie_spacing_m = susp.getDouble("bogie_spacing_m", 0.0, 40.0, "metres between bogie centres");
  susp.finish();
  const YamlValue run_value = root.get("run");
  sc.run = readRun(run_value.asMap(), sc.track);
  {
    const SpeedProfile profile(sc.run);
    Track track(sc.track, sc.seed);
    if (profile.startChainage() < 0.0 || profile.endChainage() > track.length()) {
      run_value.failMessage("the run leaves the line: it covers chainage " + std::to_string(profile.startChainage()) +
                     " .. " + std::to_string(profile.endChainage()) + " m but the line is " +
                     std::to_string(track.length()) + " m long");
    }
  }
  sc.scene = readScene(root.getMap("scene"));
  const YamlMap streams = root.getMap("streams");
  sc.imu_timing = readTiming(streams.getMap("imu"));
  sc.odometer_timing = readTiming(streams.getMap("odometer"));
  sc.gnss_timing = readTiming(streams.getMap("gnss"));
  sc.lidar_timing = readTiming(streams.getMap("lidar"));
  sc.camera_timing = readTiming(streams.getMap("camera"));
  streams.finish();
  root.finish();
  return sc;
}

io::Calibration Scenario::calibration() const {
  io::Calibration c;
  c.rig_name = rig.name;
  c.gravity = rig.gravity_mps2;
  c.imu_rate_hz = rig.imu.rate_hz;
  c.imu.gyro_noise_density = rig.imu.gyro_noise_density;
  c.imu.accel_noise_density = rig.imu.accel_noise_density;
  c.imu.gyro_bias_random_walk = rig.imu.gyro_bias_random_walk;
  c.imu.accel_bias_random_walk = rig.imu.accel_bias_random_walk;
  c.odom_rate_hz = rig.odometer.rate_hz;
  c.odom_speed_noise = rig.odometer.speed_noise_mps;
  // Gauss-Markov sigma^2 = q tau / 2 -> equivalent random-walk density q = sigma sqrt(2 / tau).
  c.odom_scale_random_walk = rig.odometer.scale_sigma * std::sqrt(2.0 / rig.odometer.scale_correlation_time_s);
  c.T_b_o = rig.T_b_o;
  c.gnss_rate_hz = rig.gnss.rate_hz;
  c.p_b_ant = rig.p_b_ant;
  c.gnss_latency_s = gnss_timing.clock_offset_s - imu_timing.clock_offset_s;
  c.T_b_l = rig.T_b_l;
  c.lidar_slot_rate_hz = rig.lidar.points_per_second;
  c.T_b_c = rig.T_b_c;
  c.origin_lat_deg = origin.lat_deg;
  c.origin_lon_deg = origin.lon_deg;
  c.origin_height_m = origin.height_m;
  return c;
}

std::string defaultConfigDir() { return RAILLOMER_CONFIG_DIR; }

std::string resolveScenarioPath(const std::string& name_or_path, const std::string& config_dir) {
  namespace fs = std::filesystem;
  const bool looks_like_path = name_or_path.find('/') != std::string::npos ||
                               (name_or_path.size() > 5 && name_or_path.substr(name_or_path.size() - 5) == ".yaml");
  if (looks_like_path || fs::exists(name_or_path)) return name_or_path;
  return (fs::path(config_dir) / "scenarios" / (name_or_path + ".yaml")).string();
}

}  // namespace raillomer::sim
