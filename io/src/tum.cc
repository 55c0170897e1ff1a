#include "raillomer/io/tum.h"

#include <cmath>
#include <fstream>
#include <stdexcept>

#include "line_reader.h"
#include "raillomer/io/text_format.h"

namespace raillomer::io {

namespace {
const char* const kTumColumns[8] = {"t_s", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw"};
// EuRoC pose CSVs carry normalized quaternions printed with ~6-17 digits.
constexpr double kEurocQuaternionNormTolerance = 1e-3;
}  // namespace

std::vector<StampedPose> readTum(const std::string& path, const TumReadOptions& options,
                                 std::vector<long>* dropped_lines) {
  detail::LineReader reader(path, "TUM trajectory file");
  std::vector<StampedPose> poses;
  std::string line;
  std::vector<std::string_view> fields;
  while (reader.next(line, /*allow_unterminated_last_line=*/false)) {
    detail::splitBlanks(line, fields);
    if (fields.empty())
      reader.fail("empty line; expected 't x y z qx qy qz qw' (8 numbers) or a '#' comment");
    if (fields[0].front() == '#') continue;
    if (fields.size() != 8)
      reader.fail("wrong column count: found " + std::to_string(fields.size()) +
                  " fields, expected 8 ('t x y z qx qy qz qw', blank-separated)");
    double v[8];
    for (int i = 0; i < 8; ++i) v[i] = detail::finiteField(reader, fields, i, kTumColumns[i]);
    StampedPose p;
    p.t = v[0];
    p.p = Eigen::Vector3d(v[1], v[2], v[3]);
    p.q = Eigen::Quaterniond(v[7], v[4], v[5], v[6]);
    if (std::fabs(p.q.norm() - 1.0) > options.quaternion_norm_tolerance)
      reader.fail("quaternion (qx qy qz qw) has norm " + formatDouble(p.q.norm()) +
                  "; expected a unit quaternion (tolerance " + formatDouble(options.quaternion_norm_tolerance) + ")");
    p.q.normalize();
    if (!poses.empty() && p.t == poses.back().t && options.drop_duplicate_times) {
      if (dropped_lines) dropped_lines->push_back(reader.lineNumber());
      continue;
    }
    if (!poses.empty() && !(p.t > poses.back().t))
      reader.fail("time " + std::string(fields[0]) + " s is " + (p.t == poses.back().t ? "a duplicate of" : "before") +
                  " the previous pose's " + formatSeconds9(poses.back().t) + " s; expected strictly increasing times");
    poses.push_back(p);
  }
  if (poses.empty()) throw DataError(path, 0, "no poses; expected lines 't x y z qx qy qz qw'");
  return poses;
}

void writeTum(const std::string& path, const std::vector<StampedPose>& poses) {
  std::ofstream out(path);
  if (!out) throw DataError(path, 0, "cannot create file");
  out << "# t_s x_m y_m z_m qx qy qz qw\n";
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const auto& p = poses[i];
    if (i > 0 && !(secondsToNs(p.t) > secondsToNs(poses[i - 1].t)))
      throw std::invalid_argument("writeTum: " + path + ": pose " + std::to_string(i) +
                                  " is not after the previous one at 1 ns resolution");
    std::string line = formatSeconds9(p.t);
    for (double x : {p.p.x(), p.p.y(), p.p.z(), p.q.x(), p.q.y(), p.q.z(), p.q.w()}) {
      if (!std::isfinite(x)) throw std::invalid_argument("writeTum: " + path + ": non-finite value in pose " + std::to_string(i));
      line += ' ';
      line += formatDouble(x);
    }
    out << line << '\n';
  }
  out.close();
  if (!out) throw DataError(path, 0, "write failed");
}

std::vector<StampedPose> readEurocPoses(const std::string& path) {
  detail::LineReader reader(path, "EuRoC pose CSV file");
  std::string line;
  std::vector<std::string_view> fields;
  if (!reader.next(line) || line.empty() || line[0] != '#')
    reader.fail("expected the EuRoC header line starting with '#timestamp'");
  const char* names[8] = {"timestamp_ns", "p_x", "p_y", "p_z", "q_w", "q_x", "q_y", "q_z"};
  std::vector<StampedPose> poses;
  std::int64_t last_ns = 0;
  while (reader.next(line)) {
    detail::splitChar(line, ',', fields);
    if (fields.size() < 8)
      reader.fail("wrong column count: found " + std::to_string(fields.size()) +
                  " fields, expected at least 8 (timestamp_ns, p_x, p_y, p_z, q_w, q_x, q_y, q_z)");
    for (auto& f : fields) {
      while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
      while (!f.empty() && f.back() == ' ') f.remove_suffix(1);
    }
    const auto t_ns = parseInt64(fields[0]);
    if (!t_ns) reader.fail("column 1 (timestamp_ns): '" + std::string(fields[0]) + "' is not an integer nanosecond time");
    if (!poses.empty() && *t_ns <= last_ns)
      reader.fail("time " + std::to_string(*t_ns) + " ns is not after the previous line's; expected strictly increasing times");
    last_ns = *t_ns;
    double v[8];
    for (int i = 1; i < 8; ++i) v[i] = detail::finiteField(reader, fields, i, names[i]);
    StampedPose p;
    p.t = nsToSeconds(*t_ns);
    p.p = Eigen::Vector3d(v[1], v[2], v[3]);
    p.q = Eigen::Quaterniond(v[4], v[5], v[6], v[7]);
    if (std::fabs(p.q.norm() - 1.0) > kEurocQuaternionNormTolerance)
      reader.fail("quaternion (q_w q_x q_y q_z) has norm " + formatDouble(p.q.norm()) + "; expected a unit quaternion");
    p.q.normalize();
    poses.push_back(p);
  }
  if (poses.empty()) throw DataError(path, 0, "no poses after the header");
  return poses;
}

}  // namespace raillomer::io
