#include "raillomer/io/kitti_oxts.h"

#include <GeographicLib/Geocentric.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string_view>

#include <Eigen/Geometry>

#include "line_reader.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/text_format.h"

namespace raillomer::io {

namespace {

constexpr std::size_t kOxtsFields = 30;
const char* const kOxtsNames[kOxtsFields] = {
    "lat", "lon", "alt", "roll", "pitch", "yaw", "vn", "ve", "vf", "vl", "vu", "ax", "ay", "az", "af",
    "al", "au", "wx", "wy", "wz", "wf", "wl", "wu", "pos_accuracy", "vel_accuracy", "navstat", "numsats",
    "posmode", "velmode", "orimode"};

bool allDigits(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  return true;
}

// Days from 1970-01-01 of a proleptic Gregorian date (the usual era-based civil-day count).
std::int64_t daysFromCivil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2 ? 1 : 0;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

struct Stamp {
  std::int64_t day = 0;      // days since 1970-01-01
  std::int64_t ns_of_day = 0;
  std::string date;
};

// "YYYY-MM-DD HH:MM:SS.fffffffff" (1 to 9 fractional digits, or none).
Stamp parseStamp(const detail::LineReader& r, const std::string& line) {
  const std::string expect = "; expected 'YYYY-MM-DD HH:MM:SS.fffffffff'";
  if (line.size() < 19 || line[4] != '-' || line[7] != '-' || line[10] != ' ' || line[13] != ':' || line[16] != ':')
    r.fail("timestamp '" + line + "' is malformed" + expect);
  const std::string_view v(line);
  if (!allDigits(v.substr(0, 4)) || !allDigits(v.substr(5, 2)) || !allDigits(v.substr(8, 2)) ||
      !allDigits(v.substr(11, 2)) || !allDigits(v.substr(14, 2)))
    r.fail("timestamp '" + line + "' has a non-digit in the date or time" + expect);
  const int year = std::stoi(line.substr(0, 4)), month = std::stoi(line.substr(5, 2)), day = std::stoi(line.substr(8, 2));
  const int hour = std::stoi(line.substr(11, 2)), minute = std::stoi(line.substr(14, 2));
  const std::string_view sec = v.substr(17);
  const auto sec_ns = parseSecondsToNs(sec);
  if (!sec_ns || sec.size() < 2 || !allDigits(sec.substr(0, 2)) || (sec.size() > 2 && sec[2] != '.'))
    r.fail("timestamp '" + line + "': seconds '" + std::string(sec) + "' are malformed" + expect);
  if (month < 1 || month > 12 || day < 1 || day > 31 || hour > 23 || minute > 59 || *sec_ns >= 61000000000LL)
    r.fail("timestamp '" + line + "' has a field out of range (month 1-12, day 1-31, hour 0-23, minute 0-59, second < 61)");
  Stamp s;
  s.day = daysFromCivil(year, static_cast<unsigned>(month), static_cast<unsigned>(day));
  s.ns_of_day = (static_cast<std::int64_t>(hour) * 3600 + minute * 60) * 1000000000LL + *sec_ns;
  s.date = line.substr(0, 10);
  return s;
}

int modeField(const detail::LineReader& r, const std::vector<std::string_view>& f, std::size_t i) {
  const double x = detail::finiteField(r, f, i, kOxtsNames[i]);
  if (x != std::floor(x) || std::fabs(x) > 1000.0)
    r.fail("column " + std::to_string(i + 1) + " (" + kOxtsNames[i] + "): '" + std::string(f[i]) +
           "' is not an integer flag");
  return static_cast<int>(x);
}

OxtsRecord readRecord(const std::string& path) {
  detail::LineReader r(path, "KITTI OXTS data file");
  std::string line;
  // KITTI's own files end with '\n'; one written by another tool may not, and the field count
  // below still catches a cut-short record.
  if (!r.next(line, true)) throw DataError(path, 1, "empty file; expected one line of 30 OXTS numbers");
  std::vector<std::string_view> f;
  detail::splitBlanks(line, f);
  if (f.size() != kOxtsFields)
    r.fail("wrong field count: found " + std::to_string(f.size()) + " numbers, expected 30 (lat lon alt roll pitch yaw "
           "vn ve vf vl vu ax ay az af al au wx wy wz wf wl wu pos_accuracy vel_accuracy navstat numsats posmode "
           "velmode orimode)");
  double v[kOxtsFields];
  for (std::size_t i = 0; i < 25; ++i) v[i] = detail::finiteField(r, f, i, kOxtsNames[i]);
  OxtsRecord o;
  o.lat_deg = v[0];
  o.lon_deg = v[1];
  if (!(std::fabs(o.lat_deg) <= 90.0)) r.fail("column 1 (lat) = " + formatDouble(o.lat_deg) + "; expected [-90, 90] deg");
  if (!(std::fabs(o.lon_deg) <= 180.0)) r.fail("column 2 (lon) = " + formatDouble(o.lon_deg) + "; expected [-180, 180] deg");
  o.alt_m = v[2];
  o.roll_rad = v[3];
  o.pitch_rad = v[4];
  o.yaw_rad = v[5];
  o.vn_m_s = v[6];
  o.ve_m_s = v[7];
  o.v_level_m_s = Eigen::Vector3d(v[8], v[9], v[10]);
  o.accel_b_m_s2 = Eigen::Vector3d(v[11], v[12], v[13]);
  o.accel_level_m_s2 = Eigen::Vector3d(v[14], v[15], v[16]);
  o.gyro_b_rad_s = Eigen::Vector3d(v[17], v[18], v[19]);
  o.gyro_level_rad_s = Eigen::Vector3d(v[20], v[21], v[22]);
  o.pos_accuracy_m = v[23];
  o.vel_accuracy_m_s = v[24];
  // A 1-sigma accuracy must be positive: 0 would make a singular (infinitely trusted) covariance.
  if (!(o.pos_accuracy_m > 0.0))
    r.fail("column 24 (pos_accuracy) = " + formatDouble(o.pos_accuracy_m) + "; expected a positive accuracy in m");
  if (!(o.vel_accuracy_m_s > 0.0))
    r.fail("column 25 (vel_accuracy) = " + formatDouble(o.vel_accuracy_m_s) + "; expected a positive accuracy in m/s");
  o.navstat = modeField(r, f, 25);
  o.numsats = modeField(r, f, 26);
  o.posmode = modeField(r, f, 27);
  o.velmode = modeField(r, f, 28);
  o.orimode = modeField(r, f, 29);
  if (r.next(line, true))
    r.fail("unexpected second line; a KITTI OXTS data file holds exactly one record");
  return o;
}

std::string dataFileName(const std::string& dir, std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%010zu.txt", index);
  return dir + "/data/" + name;
}

// GeographicLib's rotation (row-major M) taking local east-north-up components at (lat, lon) to ECEF.
Eigen::Matrix3d R_ecef_enu(double lat_deg, double lon_deg, double height_m) {
  std::vector<double> m(9);
  double x, y, z;
  GeographicLib::Geocentric::WGS84().Forward(lat_deg, lon_deg, height_m, x, y, z, m);
  Eigen::Matrix3d R;
  R << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
  return R;
}

}  // namespace

KittiOxtsLog readKittiOxts(const std::string& oxts_dir) {
  KittiOxtsLog log;
  log.directory = oxts_dir;
  detail::LineReader r(oxts_dir + "/timestamps.txt", "KITTI OXTS timestamps file");
  std::string line;
  std::int64_t first_day = 0;
  while (r.next(line, true)) {
    const Stamp s = parseStamp(r, line);
    if (log.frames.empty()) {
      first_day = s.day;
      log.first_date = s.date;
    }
    KittiOxtsFrame frame;
    frame.t_ns = (s.day - first_day) * 86400LL * 1000000000LL + s.ns_of_day;
    if (!log.frames.empty() && frame.t_ns <= log.frames.back().t_ns)
      r.fail("timestamp '" + line + "' is " + (frame.t_ns == log.frames.back().t_ns ? "equal to" : "before") +
             " the previous line's; expected strictly increasing times");
    frame.t = nsToSeconds(frame.t_ns);
    frame.oxts = readRecord(dataFileName(oxts_dir, log.frames.size()));
    log.frames.push_back(frame);
  }
  if (log.frames.empty()) throw DataError(r.path(), 0, "no timestamps; expected one line per OXTS frame");
  const std::string extra = dataFileName(oxts_dir, log.frames.size());
  if (std::filesystem::exists(extra))
    throw DataError(extra, 0, "data file without a timestamp: timestamps.txt lists " + std::to_string(log.frames.size()) +
                                  " frames (0.." + std::to_string(log.frames.size() - 1) + ")");
  return log;
}

ImuSample kittiOxtsImu(const KittiOxtsFrame& frame) {
  ImuSample s;
  s.t = frame.t;
  s.gyro_b = frame.oxts.gyro_b_rad_s;
  s.accel_b = frame.oxts.accel_b_m_s2;
  return s;
}

OdometerSample kittiOxtsForwardSpeed(const KittiOxtsFrame& frame) {
  return OdometerSample{frame.t, frame.oxts.v_level_m_s.x()};
}

std::optional<GnssFix> kittiOxtsGnssFix(const KittiOxtsFrame& frame, double vertical_to_horizontal_sigma_ratio) {
  if (!(std::isfinite(vertical_to_horizontal_sigma_ratio) && vertical_to_horizontal_sigma_ratio > 0.0))
    throw std::invalid_argument("kittiOxtsGnssFix: vertical_to_horizontal_sigma_ratio must be finite and > 0, got " +
                                formatDouble(vertical_to_horizontal_sigma_ratio));
  if (frame.oxts.posmode <= 0) return std::nullopt;
  GnssFix g;
  g.t = frame.t;
  g.lat_deg = frame.oxts.lat_deg;
  g.lon_deg = frame.oxts.lon_deg;
  g.height_m = frame.oxts.alt_m;
  const double s = frame.oxts.pos_accuracy_m;
  const double sv = vertical_to_horizontal_sigma_ratio * s;
  g.cov_enu = Eigen::Vector3d(s * s, s * s, sv * sv).asDiagonal();
  return g;
}

KittiOxtsGroundTruth kittiOxtsToGroundTruth(const KittiOxtsLog& log, const Geodetic& origin) {
  KittiOxtsGroundTruth out;
  out.origin = origin;
  const LocalEnu enu(origin);
  const Eigen::Matrix3d R_w_ecef = R_ecef_enu(origin.lat_deg, origin.lon_deg, origin.height_m).transpose();
  out.states.reserve(log.frames.size());
  for (const auto& f : log.frames) {
    const OxtsRecord& o = f.oxts;
    const Eigen::Matrix3d R_w_n = R_w_ecef * R_ecef_enu(o.lat_deg, o.lon_deg, o.alt_m);
    const Eigen::Matrix3d R_n_b = (Eigen::AngleAxisd(o.yaw_rad, Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(o.pitch_rad, Eigen::Vector3d::UnitY()) *
                                   Eigen::AngleAxisd(o.roll_rad, Eigen::Vector3d::UnitX()))
                                      .toRotationMatrix();
    KittiOxtsState k;
    k.state.t = f.t;
    k.state.p_w_b = enu.toEnu(Geodetic{o.lat_deg, o.lon_deg, o.alt_m});
    k.state.q_w_b = Eigen::Quaterniond(R_w_n * R_n_b).normalized();
    k.state.v_w = R_w_n * Eigen::Vector3d(o.ve_m_s, o.vn_m_s, o.v_level_m_s.z());
    k.state.odom_scale = 1.0;
    k.v_level_m_s = o.v_level_m_s;
    k.gyro_level_rad_s = o.gyro_level_rad_s;
    k.accel_level_m_s2 = o.accel_level_m_s2;
    k.filled_in = f.anyFilledIn();
    out.states.push_back(k);
  }
  return out;
}

Geodetic kittiOxtsFirstFixOrigin(const KittiOxtsLog& log) {
  for (const auto& f : log.frames)
    if (f.oxts.posmode > 0) return Geodetic{f.oxts.lat_deg, f.oxts.lon_deg, f.oxts.alt_m};
  throw DataError(log.directory, 0, "no frame with a GPS solution (posmode > 0); cannot choose an ENU origin");
}

}  // namespace raillomer::io
