#include "raillomer/io/real_data.h"

#include <cmath>

#include "line_reader.h"
#include "raillomer/io/text_format.h"

namespace raillomer::io {

namespace {

void requireCount(const detail::LineReader& r, const std::vector<std::string_view>& f, std::size_t n,
                  const std::string& layout) {
  if (f.size() != n)
    r.fail("wrong column count: found " + std::to_string(f.size()) + " fields, expected " + std::to_string(n) +
           " (" + layout + ")");
}

int integerField(const detail::LineReader& r, const std::vector<std::string_view>& f, std::size_t i,
                 const std::string& name) {
  const double x = detail::finiteField(r, f, i, name);
  if (x != std::floor(x) || std::fabs(x) > 1e9)
    r.fail("column " + std::to_string(i + 1) + " (" + name + "): '" + std::string(f[i]) + "' is not an integer");
  return static_cast<int>(x);
}

// t must be after (strict) or not before (non-strict) the previous time of the same record type.
void checkTime(const detail::LineReader& r, bool any, double previous, double t, bool strict) {
  if (!any) return;
  if (strict ? !(t > previous) : t < previous)
    r.fail("time " + formatDouble(t) + " s is " + (t == previous ? "a duplicate of" : "before") +
           " the previous record's " + formatDouble(previous) + " s; expected " +
           (strict ? "strictly increasing" : "non-decreasing") + " times");
}

}  // namespace

std::vector<KittiGpsPoint> readKittiGpsConverted(const std::string& path) {
  detail::LineReader r(path, "KITTI GPS file");
  std::string line;
  if (!r.next(line, true)) throw DataError(path, 1, "empty file; expected the header 'Time,X,Y,Z'");
  if (line != "Time,X,Y,Z") r.fail("bad header '" + line + "'; expected 'Time,X,Y,Z'");
  std::vector<KittiGpsPoint> out;
  std::vector<std::string_view> f;
  while (r.next(line, true)) {
    detail::splitChar(line, ',', f);
    requireCount(r, f, 4, "Time,X,Y,Z");
    KittiGpsPoint p;
    p.t = detail::finiteField(r, f, 0, "Time");
    p.p_enu_m = Eigen::Vector3d(detail::finiteField(r, f, 1, "X"), detail::finiteField(r, f, 2, "Y"),
                                detail::finiteField(r, f, 3, "Z"));
    checkTime(r, !out.empty(), out.empty() ? 0.0 : out.back().t, p.t, true);
    out.push_back(p);
  }
  if (out.empty()) throw DataError(path, 0, "no data rows after the header");
  return out;
}

std::vector<SmartLocPoint> readSmartLocGroundTruth(const std::string& path) {
  detail::LineReader r(path, "smartLoc ground-truth file");
  std::string line;
  std::vector<std::string_view> f;
  std::vector<SmartLocPoint> out;
  while (r.next(line, true)) {
    detail::splitBlanks(line, f);
    if (f.empty()) r.fail("empty line; expected a 'point3 t X Y Z' + 9 covariances record");
    if (f[0] != "point3") r.fail("record type '" + std::string(f[0]) + "'; expected 'point3' in a ground-truth file");
    requireCount(r, f, 14, "point3 t X Y Z and 9 covariance entries");
    SmartLocPoint p;
    p.t = detail::finiteField(r, f, 1, "t");
    p.p_ecef_m = Eigen::Vector3d(detail::finiteField(r, f, 2, "X"), detail::finiteField(r, f, 3, "Y"),
                                 detail::finiteField(r, f, 4, "Z"));
    for (std::size_t i = 5; i < 14; ++i) detail::finiteField(r, f, i, "covariance");
    checkTime(r, !out.empty(), out.empty() ? 0.0 : out.back().t, p.t, true);
    out.push_back(p);
  }
  if (out.empty()) throw DataError(path, 0, "no point3 records");
  return out;
}

SmartLocInput readSmartLocInput(const std::string& path) {
  detail::LineReader r(path, "smartLoc input file");
  std::string line;
  std::vector<std::string_view> f;
  SmartLocInput in;
  while (r.next(line, true)) {
    detail::splitBlanks(line, f);
    if (f.empty()) r.fail("empty line; expected an 'odom3' or 'pseudorange3' record");
    if (f[0] == "odom3") {
      requireCount(r, f, 14, "odom3 t vx vy vz wx wy wz and 6 variances");
      SmartLocOdometry o;
      double v[14];
      const char* names[14] = {"type", "t", "vx", "vy", "vz", "wx", "wy", "wz",
                               "cov_vx", "cov_vy", "cov_vz", "cov_wx", "cov_wy", "cov_wz"};
      for (std::size_t i = 1; i < 14; ++i) v[i] = detail::finiteField(r, f, i, names[i]);
      for (std::size_t i = 8; i < 14; ++i)
        if (v[i] < 0) r.fail("column " + std::to_string(i + 1) + " (" + names[i] + "): negative variance");
      o.t = v[1];
      o.v_vehicle_m_s = Eigen::Vector3d(v[2], v[3], v[4]);
      o.w_vehicle_rad_s = Eigen::Vector3d(v[5], v[6], v[7]);
      o.var_v_m2_s2 = Eigen::Vector3d(v[8], v[9], v[10]);
      o.var_w_rad2_s2 = Eigen::Vector3d(v[11], v[12], v[13]);
      checkTime(r, !in.odometry.empty(), in.odometry.empty() ? 0.0 : in.odometry.back().t, o.t, true);
      in.odometry.push_back(o);
    } else if (f[0] == "pseudorange3") {
      requireCount(r, f, 11, "pseudorange3 t rho var satX satY satZ satID system elev CN0");
      SmartLocPseudorange p;
      p.t = detail::finiteField(r, f, 1, "t");
      p.range_m = detail::finiteField(r, f, 2, "rho");
      p.var_m2 = detail::finiteField(r, f, 3, "var");
      if (!(p.var_m2 > 0)) r.fail("column 4 (var): variance " + std::string(f[3]) + " is not positive");
      p.p_sat_ecef_m = Eigen::Vector3d(detail::finiteField(r, f, 4, "satX"), detail::finiteField(r, f, 5, "satY"),
                                       detail::finiteField(r, f, 6, "satZ"));
      p.sat_id = integerField(r, f, 7, "satID");
      p.system = integerField(r, f, 8, "system");
      if (p.system != 1 && p.system != 2 && p.system != 4 && p.system != 8 && p.system != 16 && p.system != 32)
        r.fail("column 9 (system): " + std::to_string(p.system) + " is not one of 1, 2, 4, 8, 16, 32");
      p.elevation_deg = detail::finiteField(r, f, 9, "elev");
      p.cn0_dbhz = detail::finiteField(r, f, 10, "CN0");
      checkTime(r, !in.pseudoranges.empty(), in.pseudoranges.empty() ? 0.0 : in.pseudoranges.back().t, p.t, false);
      in.pseudoranges.push_back(p);
    } else {
      r.fail("record type '" + std::string(f[0]) + "'; expected 'odom3' or 'pseudorange3'");
    }
  }
  if (in.odometry.empty() && in.pseudoranges.empty()) throw DataError(path, 0, "no records");
  return in;
}

}  // namespace raillomer::io
