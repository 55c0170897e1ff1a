#include "raillomer/io/euroc.h"

#include <cmath>
#include <string_view>

#include "line_reader.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/text_format.h"

namespace raillomer::io {

namespace {

// EuRoC ground truth prints its quaternions with 6 decimals, yet V1_02's file has 12 rows whose
// norm is off by 1e-4 to 1.5e-4 (e.g. line 6041: 1.000105); they are real and are normalized.
// 1e-3 admits them while any corruption (a dropped sign or digit moves the norm by >> 1e-2) fails.
constexpr double kQuaternionNormTolerance = 1e-3;

void trimBlanks(std::vector<std::string_view>& fields) {
  for (auto& f : fields) {
    while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
    while (!f.empty() && (f.back() == ' ' || f.back() == '\t')) f.remove_suffix(1);
  }
}

// Checks the header line: as many fields as names, field i starting with names[i] (the unit
// text that follows, e.g. " [rad s^-1]", may vary between EuRoC tools).
void checkHeader(detail::LineReader& r, const std::vector<const char*>& names, const std::string& what) {
  std::string line;
  if (!r.next(line)) throw DataError(r.path(), 1, "empty file; expected the " + what + " header line");
  std::vector<std::string_view> f;
  detail::splitChar(line, ',', f);
  trimBlanks(f);
  std::string expected;
  for (const char* n : names) expected += (expected.empty() ? "" : ",") + std::string(n);
  if (f.size() != names.size())
    r.fail("header has " + std::to_string(f.size()) + " columns; expected the " + std::to_string(names.size()) +
           " columns of the " + what + " (" + expected + ")");
  for (std::size_t i = 0; i < names.size(); ++i)
    if (f[i].substr(0, std::string_view(names[i]).size()) != names[i])
      r.fail("header column " + std::to_string(i + 1) + " is '" + std::string(f[i]) + "'; expected '" + names[i] +
             "' (header of the " + what + ": " + expected + ")");
}

// Splits a data line, checks the column count and the strictly increasing integer ns time.
std::int64_t dataLine(const detail::LineReader& r, const std::string& line, std::size_t columns,
                      std::vector<std::string_view>& f, bool any, std::int64_t last_ns) {
  detail::splitChar(line, ',', f);
  trimBlanks(f);
  if (f.size() != columns)
    r.fail("wrong column count: found " + std::to_string(f.size()) + " fields, expected " + std::to_string(columns));
  const auto t_ns = parseInt64(f[0]);
  if (!t_ns)
    r.fail("column 1 (timestamp [ns]): '" + std::string(f[0]) +
           "' is not an integer; expected integer nanoseconds of the UNIX epoch");
  if (any && *t_ns <= last_ns)
    r.fail("timestamp " + std::to_string(*t_ns) + " ns is " + (*t_ns == last_ns ? "equal to" : "before") +
           " the previous line's " + std::to_string(last_ns) + " ns; expected strictly increasing times");
  return *t_ns;
}

Eigen::Vector3d vec3(const detail::LineReader& r, const std::vector<std::string_view>& f, std::size_t first,
                     const std::vector<const char*>& names) {
  return Eigen::Vector3d(detail::finiteField(r, f, first, names[first]),
                         detail::finiteField(r, f, first + 1, names[first + 1]),
                         detail::finiteField(r, f, first + 2, names[first + 2]));
}

}  // namespace

EurocImuLog readEurocImu(const std::string& path) {
  const std::vector<const char*> names = {"#timestamp", "w_RS_S_x", "w_RS_S_y", "w_RS_S_z",
                                          "a_RS_S_x",   "a_RS_S_y", "a_RS_S_z"};
  detail::LineReader r(path, "EuRoC IMU csv file");
  checkHeader(r, names, "EuRoC IMU csv");
  EurocImuLog log;
  std::string line;
  std::vector<std::string_view> f;
  while (r.next(line)) {
    const std::int64_t t_ns = dataLine(r, line, names.size(), f, !log.t_ns.empty(), log.t_ns.empty() ? 0 : log.t_ns.back());
    ImuSample s;
    s.t = nsToSeconds(t_ns);
    s.gyro_b = vec3(r, f, 1, names);
    s.accel_b = vec3(r, f, 4, names);
    log.t_ns.push_back(t_ns);
    log.samples.push_back(s);
  }
  if (log.samples.empty()) throw DataError(path, 0, "no IMU samples after the header; expected at least one row");
  return log;
}

EurocGroundTruthLog readEurocGroundTruthStates(const std::string& path) {
  const std::vector<const char*> names = {
      "#timestamp", "p_RS_R_x",   "p_RS_R_y",   "p_RS_R_z",   "q_RS_w",     "q_RS_x",
      "q_RS_y",     "q_RS_z",     "v_RS_R_x",   "v_RS_R_y",   "v_RS_R_z",   "b_w_RS_S_x",
      "b_w_RS_S_y", "b_w_RS_S_z", "b_a_RS_S_x", "b_a_RS_S_y", "b_a_RS_S_z"};
  detail::LineReader r(path, "EuRoC ground-truth csv file");
  checkHeader(r, names, "EuRoC state ground truth");
  EurocGroundTruthLog log;
  std::string line;
  std::vector<std::string_view> f;
  while (r.next(line)) {
    const std::int64_t t_ns = dataLine(r, line, names.size(), f, !log.t_ns.empty(), log.t_ns.empty() ? 0 : log.t_ns.back());
    GroundTruthState s;
    s.t = nsToSeconds(t_ns);
    s.p_w_b = vec3(r, f, 1, names);
    const double qw = detail::finiteField(r, f, 4, names[4]);
    const Eigen::Vector3d qxyz = vec3(r, f, 5, names);
    s.q_w_b = Eigen::Quaterniond(qw, qxyz.x(), qxyz.y(), qxyz.z());
    const double norm = s.q_w_b.norm();
    if (!(std::fabs(norm - 1.0) <= kQuaternionNormTolerance))
      r.fail("quaternion (columns 5-8, q_RS_w q_RS_x q_RS_y q_RS_z) has norm " + formatDouble(norm) +
             "; expected a unit quaternion (|norm - 1| <= " + formatDouble(kQuaternionNormTolerance) + ")");
    s.q_w_b.normalize();
    s.v_w = vec3(r, f, 8, names);
    s.gyro_bias = vec3(r, f, 11, names);
    s.accel_bias = vec3(r, f, 14, names);
    s.odom_scale = 1.0;
    log.t_ns.push_back(t_ns);
    log.states.push_back(s);
  }
  if (log.states.empty()) throw DataError(path, 0, "no ground-truth rows after the header; expected at least one row");
  return log;
}

}  // namespace raillomer::io
