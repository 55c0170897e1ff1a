#include "raillomer/io/comma2k19.h"

#include <GeographicLib/Geocentric.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string_view>

#include "line_reader.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/text_format.h"

namespace raillomer::io {

namespace {

// The reference quaternions are unit to within 1.3e-8 (SOURCE.md check 2); 1e-6 keeps a wide
// margin over that while any corrupted component (|error| >> 1e-3) is rejected.
constexpr double kQuaternionNormTolerance = 1e-6;

constexpr const char* kImuHeader =
    "t_boot_s,acc_fwd_mps2,acc_right_mps2,acc_down_mps2,gyro_fwd_radps,gyro_right_radps,gyro_down_radps,"
    "gyro_uncal_fwd_radps,gyro_uncal_right_radps,gyro_uncal_down_radps";
constexpr const char* kCanHeader = "t_boot_s,car_speed_mps,wheel_fl_mps,wheel_fr_mps,wheel_rl_mps,wheel_rr_mps";
constexpr const char* kFixHeader = "t_boot_s,lat_deg,lon_deg,speed_mps,utc_timestamp_ms,altitude_m,bearing_deg";
constexpr const char* kPoseHeader =
    "t_boot_s,gps_week,gps_tow_s,x_ecef_m,y_ecef_m,z_ecef_m,vx_ecef_mps,vy_ecef_mps,vz_ecef_mps,qw,qx,qy,qz";

// Reads a comma2k19 csv: checks the exact header and calls row(fields) for every data line after
// checking its column count and its strictly increasing boot time (column 1).
template <typename RowFn>
void readCsv(const std::string& path, const std::string& what, const char* header, RowFn row) {
  detail::LineReader r(path, what);
  std::string line;
  if (!r.next(line)) throw DataError(path, 1, std::string("empty file; expected the header '") + header + "'");
  if (line != header) r.fail("bad header '" + line + "'; expected '" + header + "'");
  std::vector<std::string_view> names;
  detail::splitChar(header, ',', names);
  std::vector<std::string_view> f;
  bool any = false;
  double last_t = 0.0;
  while (r.next(line)) {
    detail::splitChar(line, ',', f);
    if (f.size() != names.size())
      r.fail("wrong column count: found " + std::to_string(f.size()) + " fields, expected " +
             std::to_string(names.size()) + " (" + header + ")");
    const double t = detail::finiteField(r, f, 0, "t_boot_s");
    if (any && !(t > last_t))
      r.fail("time " + formatDouble(t) + " s is " + (t == last_t ? "equal to" : "before") + " the previous row's " +
             formatDouble(last_t) + " s; expected strictly increasing boot times");
    any = true;
    last_t = t;
    auto field = [&](std::size_t i) { return detail::finiteField(r, f, i, std::string(names[i])); };
    row(r, t, field);
  }
  if (!any) throw DataError(path, 0, "no data rows after the header; expected at least one row");
}

// Where a record came from, for messages: a csv line, or a row of .npy arrays (line 0, the row
// number in the message).
struct Where {
  std::string file;
  long line = 0;
  std::string prefix;
  [[noreturn]] void fail(const std::string& message) const { throw DataError(file, line, prefix + message); }
};

Where csvWhere(const detail::LineReader& r) { return Where{r.path(), r.lineNumber(), ""}; }

void requireRange(const Where& w, double x, double lo, double hi, const std::string& column) {
  if (!(x >= lo && x <= hi))
    w.fail(column + " = " + formatDouble(x) + " is out of range; expected a value in [" + formatDouble(lo) + ", " +
           formatDouble(hi) + "]");
}

// w_speed locates car_speed, w_wheels the wheel speeds (one csv line, or two .npy files).
void validateCan(const Where& w_speed, const Where& w_wheels, const Comma2k19CanSpeed& s) {
  if (s.car_speed_m_s < 0.0)
    w_speed.fail("car_speed_mps = " + formatDouble(s.car_speed_m_s) +
           " is negative; expected a speed magnitude >= 0 (Toyota CAN speeds are unsigned)");
  const char* names[4] = {"wheel_fl_mps", "wheel_fr_mps", "wheel_rl_mps", "wheel_rr_mps"};
  for (std::size_t k = 0; k < 4; ++k)
    if (s.wheel_m_s[k] < 0.0)
      w_wheels.fail(std::string(names[k]) + " = " + formatDouble(s.wheel_m_s[k]) +
                    " is negative; expected a speed magnitude >= 0");
}

void validateFix(const Where& w, const Comma2k19Fix& x) {
  requireRange(w, x.lat_deg, -90.0, 90.0, "lat_deg");
  requireRange(w, x.lon_deg, -180.0, 180.0, "lon_deg");
  if (x.speed_m_s < 0.0) w.fail("speed_mps = " + formatDouble(x.speed_m_s) + " is negative; expected >= 0");
}

// Checks week and time of week (located by w_time) and the quaternion norm (w_q), then normalizes
// the quaternion.
void finishPose(const Where& w_time, const Where& w_q, double week, Comma2k19Pose& p) {
  if (week != std::floor(week) || week < 0.0 || week > 1e5)
    w_time.fail("gps_week = " + formatDouble(week) + " is not a GPS week number; expected an integer >= 0");
  p.gps_week = static_cast<int>(week);
  requireRange(w_time, p.gps_tow_s, 0.0, 7.0 * 86400.0, "gps_tow_s");
  const double norm = p.q_ecef_c.norm();
  if (!(std::fabs(norm - 1.0) <= kQuaternionNormTolerance))
    w_q.fail("quaternion (qw qx qy qz) has norm " + formatDouble(norm) + "; expected a unit quaternion (|norm - 1| <= " +
           formatDouble(kQuaternionNormTolerance) + ")");
  p.q_ecef_c.normalize();
}

}  // namespace

std::vector<ImuSample> readComma2k19Imu(const std::string& path, Comma2k19Gyro gyro) {
  std::vector<ImuSample> out;
  const std::size_t g0 = gyro == Comma2k19Gyro::kBiasCorrected ? 4 : 7;
  readCsv(path, "comma2k19 IMU csv file", kImuHeader, [&](const detail::LineReader&, double t, auto field) {
    ImuSample s;
    s.t = t;
    s.accel_b = Eigen::Vector3d(field(1), field(2), field(3));
    s.gyro_b = Eigen::Vector3d(field(g0), field(g0 + 1), field(g0 + 2));
    // The unused gyro columns are still validated: a corrupt line is an error either way.
    const std::size_t other = g0 == 4 ? 7 : 4;
    for (std::size_t i = other; i < other + 3; ++i) field(i);
    out.push_back(s);
  });
  return out;
}

std::vector<Comma2k19CanSpeed> readComma2k19CanSpeed(const std::string& path) {
  std::vector<Comma2k19CanSpeed> out;
  readCsv(path, "comma2k19 CAN speed csv file", kCanHeader, [&](const detail::LineReader& r, double t, auto field) {
    Comma2k19CanSpeed s;
    s.t = t;
    s.car_speed_m_s = field(1);
    for (std::size_t k = 0; k < 4; ++k) s.wheel_m_s[k] = field(2 + k);
    validateCan(csvWhere(r), csvWhere(r), s);
    out.push_back(s);
  });
  return out;
}

std::vector<OdometerSample> comma2k19Odometer(const std::vector<Comma2k19CanSpeed>& can) {
  std::vector<OdometerSample> out;
  out.reserve(can.size());
  for (const auto& c : can) out.push_back(OdometerSample{c.t, c.car_speed_m_s});
  return out;
}

std::vector<Comma2k19Fix> readComma2k19GnssFixes(const std::string& path) {
  std::vector<Comma2k19Fix> out;
  readCsv(path, "comma2k19 GNSS fix csv file", kFixHeader, [&](const detail::LineReader& r, double t, auto field) {
    Comma2k19Fix x;
    x.t = t;
    x.lat_deg = field(1);
    x.lon_deg = field(2);
    x.speed_m_s = field(3);
    x.utc_ms = field(4);
    x.height_m = field(5);
    x.bearing_deg = field(6);
    validateFix(csvWhere(r), x);
    out.push_back(x);
  });
  return out;
}

GnssFix toGnssFix(const Comma2k19Fix& fix, double sigma_horizontal_m, double sigma_vertical_m) {
  if (!(std::isfinite(sigma_horizontal_m) && sigma_horizontal_m > 0.0 && std::isfinite(sigma_vertical_m) &&
        sigma_vertical_m > 0.0))
    throw std::invalid_argument("toGnssFix: sigmas must be finite and > 0 (got horizontal " +
                                formatDouble(sigma_horizontal_m) + " m, vertical " + formatDouble(sigma_vertical_m) +
                                " m)");
  GnssFix g;
  g.t = fix.t;
  g.lat_deg = fix.lat_deg;
  g.lon_deg = fix.lon_deg;
  g.height_m = fix.height_m;
  g.cov_enu = Eigen::Vector3d(sigma_horizontal_m * sigma_horizontal_m, sigma_horizontal_m * sigma_horizontal_m,
                              sigma_vertical_m * sigma_vertical_m)
                  .asDiagonal();
  return g;
}

std::vector<Comma2k19Pose> readComma2k19GroundTruth(const std::string& path) {
  std::vector<Comma2k19Pose> out;
  readCsv(path, "comma2k19 reference pose csv file", kPoseHeader, [&](const detail::LineReader& r, double t, auto field) {
    Comma2k19Pose p;
    p.t = t;
    const double week = field(1);
    p.gps_tow_s = field(2);
    p.p_ecef_c = Eigen::Vector3d(field(3), field(4), field(5));
    p.v_ecef = Eigen::Vector3d(field(6), field(7), field(8));
    p.q_ecef_c = Eigen::Quaterniond(field(9), field(10), field(11), field(12));
    finishPose(csvWhere(r), csvWhere(r), week, p);
    out.push_back(p);
  });
  return out;
}

Comma2k19GroundTruthEnu comma2k19GroundTruthToEnu(const std::vector<Comma2k19Pose>& poses) {
  if (poses.empty()) throw std::invalid_argument("comma2k19GroundTruthToEnu: no poses");
  Comma2k19GroundTruthEnu out;
  out.origin = ecefToGeodetic(poses.front().p_ecef_c);
  const LocalEnu enu(out.origin);
  // GeographicLib's M (row-major) maps local east-north-up components at the point to ECEF.
  std::vector<double> m(9);
  double x, y, z;
  GeographicLib::Geocentric::WGS84().Forward(out.origin.lat_deg, out.origin.lon_deg, out.origin.height_m, x, y, z, m);
  Eigen::Matrix3d R_ecef_w;
  R_ecef_w << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
  const Eigen::Matrix3d R_w_ecef = R_ecef_w.transpose();
  const Eigen::Quaterniond q_w_ecef(R_w_ecef);
  out.states.reserve(poses.size());
  for (const auto& p : poses) {
    GroundTruthState s;
    s.t = p.t;
    s.p_w_b = enu.toEnu(ecefToGeodetic(p.p_ecef_c));
    s.q_w_b = (q_w_ecef * p.q_ecef_c).normalized();
    s.v_w = R_w_ecef * p.v_ecef;
    s.odom_scale = 1.0;
    out.states.push_back(s);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// NumPy .npy

namespace {

[[noreturn]] void npyFail(const std::string& path, const std::string& message) {
  throw DataError(path, 0, "not a valid float64 .npy file: " + message);
}

// Value text after `'key':` in the header dict, up to the next top-level ',' or '}'.
std::string_view npyValue(const std::string& path, std::string_view dict, const std::string& key) {
  const std::string quoted = "'" + key + "'";
  const auto k = dict.find(quoted);
  if (k == std::string_view::npos) npyFail(path, "header dict has no " + quoted + " key (header: " + std::string(dict) + ")");
  auto pos = dict.find(':', k + quoted.size());
  if (pos == std::string_view::npos) npyFail(path, "no ':' after " + quoted + " in the header dict");
  ++pos;
  while (pos < dict.size() && dict[pos] == ' ') ++pos;
  std::size_t end = pos;
  int depth = 0;
  while (end < dict.size()) {
    const char c = dict[end];
    if (c == '(') ++depth;
    if (c == ')') --depth;
    if (depth == 0 && (c == ',' || c == '}')) break;
    ++end;
  }
  std::string_view v = dict.substr(pos, end - pos);
  while (!v.empty() && v.back() == ' ') v.remove_suffix(1);
  return v;
}

bool hostIsLittleEndian() {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

}  // namespace

NpyArray readNpyFloat64(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, 0, "cannot open .npy file (missing or unreadable)");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0)
    npyFail(path, "bad magic at byte 0; expected \\x93NUMPY");
  const int major = static_cast<unsigned char>(bytes[6]);
  std::size_t header_len = 0, dict_start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (static_cast<std::size_t>(static_cast<unsigned char>(bytes[9])) << 8);
    dict_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) npyFail(path, "file ends inside the header length at byte 8");
    for (int i = 3; i >= 0; --i) header_len = (header_len << 8) | static_cast<unsigned char>(bytes[8 + i]);
    dict_start = 12;
  } else {
    npyFail(path, "format version " + std::to_string(major) + " at byte 6; expected 1, 2 or 3");
  }
  if (dict_start + header_len > bytes.size())
    npyFail(path, "header of " + std::to_string(header_len) + " bytes runs past the end of the file");
  const std::string_view dict(bytes.data() + dict_start, header_len);

  const std::string_view descr = npyValue(path, dict, "descr");
  if (descr != "'<f8'")
    npyFail(path, "dtype " + std::string(descr) + "; expected '<f8' (little-endian float64)");
  const std::string_view order = npyValue(path, dict, "fortran_order");
  NpyArray a;
  if (order == "True") a.file_was_fortran_order = true;
  else if (order != "False") npyFail(path, "fortran_order '" + std::string(order) + "'; expected True or False");

  std::string_view shape = npyValue(path, dict, "shape");
  if (shape.size() < 2 || shape.front() != '(' || shape.back() != ')')
    npyFail(path, "shape '" + std::string(shape) + "'; expected a tuple like (6256, 3)");
  shape = shape.substr(1, shape.size() - 2);
  std::vector<std::string_view> dims;
  detail::splitChar(shape, ',', dims);
  for (auto d : dims) {
    while (!d.empty() && d.front() == ' ') d.remove_prefix(1);
    while (!d.empty() && d.back() == ' ') d.remove_suffix(1);
    if (d.empty()) continue;  // "(6256,)" has a trailing comma
    const auto n = parseInt64(d);
    if (!n || *n < 0) npyFail(path, "shape entry '" + std::string(d) + "' is not a non-negative integer");
    a.shape.push_back(static_cast<std::size_t>(*n));
  }
  std::size_t count = 1;
  for (std::size_t n : a.shape) count *= n;
  const std::size_t data_start = dict_start + header_len;
  if (bytes.size() - data_start != count * 8)
    npyFail(path, "data section at byte " + std::to_string(data_start) + " has " + std::to_string(bytes.size() - data_start) +
                      " bytes; expected " + std::to_string(count * 8) + " for shape " + std::string(npyValue(path, dict, "shape")) +
                      " of float64");

  std::vector<double> raw(count);
  std::memcpy(raw.data(), bytes.data() + data_start, count * 8);
  if (!hostIsLittleEndian()) {
    for (double& v : raw) {
      unsigned char b[8];
      std::memcpy(b, &v, 8);
      for (int i = 0; i < 4; ++i) std::swap(b[i], b[7 - i]);
      std::memcpy(&v, b, 8);
    }
  }
  if (!a.file_was_fortran_order || a.shape.size() < 2) {
    a.data = std::move(raw);
    return a;
  }
  // Fortran order: the first index varies fastest. Walk the C-order multi-index and gather.
  a.data.resize(count);
  const std::size_t nd = a.shape.size();
  std::vector<std::size_t> stride_f(nd, 1);
  for (std::size_t k = 1; k < nd; ++k) stride_f[k] = stride_f[k - 1] * a.shape[k - 1];
  std::vector<std::size_t> idx(nd, 0);
  for (std::size_t c = 0; c < count; ++c) {
    std::size_t off = 0;
    for (std::size_t k = 0; k < nd; ++k) off += idx[k] * stride_f[k];
    a.data[c] = raw[off];
    for (std::size_t k = nd; k-- > 0;) {  // increment the C-order index, last axis fastest
      if (++idx[k] < a.shape[k]) break;
      idx[k] = 0;
    }
  }
  return a;
}

// ---------------------------------------------------------------------------------------------
// comma2k19 segments in their .npy layout

namespace {

std::string rowText(std::size_t i) { return "row " + std::to_string(i + 1); }

// Reads a 2-D (rows x cols) array, or a 1-D one when cols == 0; rows == 0 accepts any count.
// Every value must be finite.
NpyArray loadNpy(const std::string& path, std::size_t rows, std::size_t cols) {
  NpyArray a = readNpyFloat64(path);
  const bool ok = cols == 0 ? a.shape.size() == 1 : (a.shape.size() == 2 && a.shape[1] == cols);
  auto shapeText = [](const std::vector<std::size_t>& sh) {
    std::string t = "(";
    for (std::size_t k = 0; k < sh.size(); ++k) t += (k ? ", " : "") + std::to_string(sh[k]);
    return t + (sh.size() == 1 ? ",)" : ")");
  };
  if (!ok || (rows != 0 && a.shape[0] != rows))
    throw DataError(path, 0,
                    "array shape " + shapeText(a.shape) + "; expected " +
                        (cols == 0 ? "(" + (rows ? std::to_string(rows) : std::string("N")) + ",)"
                                   : "(" + (rows ? std::to_string(rows) : std::string("N")) + ", " +
                                         std::to_string(cols) + ")"));
  const std::size_t width = cols == 0 ? 1 : cols;
  for (std::size_t k = 0; k < a.data.size(); ++k)
    if (!std::isfinite(a.data[k]))
      throw DataError(path, 0,
                      rowText(k / width) + ", column " + std::to_string(k % width + 1) + ": value " +
                          formatDouble(a.data[k]) + " is not finite; expected a finite number");
  return a;
}

// A time array (N,), strictly increasing.
NpyArray loadTimes(const std::string& path) {
  NpyArray t = loadNpy(path, 0, 0);
  if (t.data.empty()) throw DataError(path, 0, "no samples; expected at least one time");
  for (std::size_t i = 1; i < t.data.size(); ++i)
    if (!(t.data[i] > t.data[i - 1]))
      throw DataError(path, 0,
                      rowText(i) + ": time " + formatDouble(t.data[i]) + " s is not after the previous row's " +
                          formatDouble(t.data[i - 1]) + " s; expected strictly increasing boot times");
  return t;
}

void requireSameTimes(const NpyArray& a, const std::string& path_a, const std::string& path_b) {
  const NpyArray b = readNpyFloat64(path_b);
  if (b.shape != a.shape || b.data != a.data) {
    std::size_t i = 0;
    while (i < a.data.size() && i < b.data.size() && a.data[i] == b.data[i]) ++i;
    throw DataError(path_b, 0,
                    "times differ from " + path_a + " (first at " + rowText(i) +
                        "); expected the arrays of one record to share one time base");
  }
}

Where npyWhere(const std::string& path, std::size_t row) { return Where{path, 0, rowText(row) + ": "}; }

}  // namespace

std::vector<ImuSample> readComma2k19ImuNpy(const std::string& segment_dir, Comma2k19Gyro gyro) {
  const std::string imu = segment_dir + "/processed_log/IMU/";
  const std::string gyro_name = gyro == Comma2k19Gyro::kBiasCorrected ? "gyro" : "gyro_uncalibrated";
  const NpyArray t = loadTimes(imu + "accelerometer/t");
  requireSameTimes(t, imu + "accelerometer/t", imu + gyro_name + "/t");
  const std::size_t n = t.data.size();
  const NpyArray acc = loadNpy(imu + "accelerometer/value", n, 3);
  const NpyArray w = loadNpy(imu + gyro_name + "/value", n, 3);
  std::vector<ImuSample> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i].t = t.data[i];
    out[i].accel_b = Eigen::Vector3d(acc.at(i, 0), acc.at(i, 1), acc.at(i, 2));
    out[i].gyro_b = Eigen::Vector3d(w.at(i, 0), w.at(i, 1), w.at(i, 2));
  }
  return out;
}

std::vector<Comma2k19CanSpeed> readComma2k19CanSpeedNpy(const std::string& segment_dir) {
  const std::string can = segment_dir + "/processed_log/CAN/";
  const NpyArray t = loadTimes(can + "speed/t");
  requireSameTimes(t, can + "speed/t", can + "wheel_speed/t");
  const std::size_t n = t.data.size();
  const NpyArray speed = loadNpy(can + "speed/value", n, 1);
  const NpyArray wheels = loadNpy(can + "wheel_speed/value", n, 4);
  std::vector<Comma2k19CanSpeed> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i].t = t.data[i];
    out[i].car_speed_m_s = speed.data[i];
    for (std::size_t k = 0; k < 4; ++k) out[i].wheel_m_s[k] = wheels.at(i, k);
    validateCan(npyWhere(can + "speed/value", i), npyWhere(can + "wheel_speed/value", i), out[i]);
  }
  return out;
}

std::vector<Comma2k19Fix> readComma2k19GnssFixesNpy(const std::string& segment_dir, Comma2k19Receiver receiver) {
  const std::string dir = segment_dir + "/processed_log/GNSS/" +
                          (receiver == Comma2k19Receiver::kUblox ? "live_gnss_ublox/" : "live_gnss_qcom/");
  const NpyArray t = loadTimes(dir + "t");
  const std::size_t n = t.data.size();
  const NpyArray v = loadNpy(dir + "value", n, 6);  // lat, lon, speed, utc ms, altitude, bearing
  std::vector<Comma2k19Fix> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    Comma2k19Fix& x = out[i];
    x.t = t.data[i];
    x.lat_deg = v.at(i, 0);
    x.lon_deg = v.at(i, 1);
    x.speed_m_s = v.at(i, 2);
    x.utc_ms = v.at(i, 3);
    x.height_m = v.at(i, 4);
    x.bearing_deg = v.at(i, 5);
    validateFix(npyWhere(dir + "value", i), x);
  }
  return out;
}

std::vector<Comma2k19Pose> readComma2k19GroundTruthNpy(const std::string& segment_dir) {
  const std::string dir = segment_dir + "/global_pose/";
  const NpyArray t = loadTimes(dir + "frame_times");
  const std::size_t n = t.data.size();
  const NpyArray gps = loadNpy(dir + "frame_gps_times", n, 2);
  const NpyArray pos = loadNpy(dir + "frame_positions", n, 3);
  const NpyArray vel = loadNpy(dir + "frame_velocities", n, 3);
  const NpyArray q = loadNpy(dir + "frame_orientations", n, 4);  // w x y z
  std::vector<Comma2k19Pose> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    Comma2k19Pose& p = out[i];
    p.t = t.data[i];
    p.gps_tow_s = gps.at(i, 1);
    p.p_ecef_c = Eigen::Vector3d(pos.at(i, 0), pos.at(i, 1), pos.at(i, 2));
    p.v_ecef = Eigen::Vector3d(vel.at(i, 0), vel.at(i, 1), vel.at(i, 2));
    p.q_ecef_c = Eigen::Quaterniond(q.at(i, 0), q.at(i, 1), q.at(i, 2), q.at(i, 3));
    finishPose(npyWhere(dir + "frame_gps_times", i), npyWhere(dir + "frame_orientations", i), gps.at(i, 0), p);
  }
  return out;
}

}  // namespace raillomer::io
