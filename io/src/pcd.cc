#include "raillomer/io/pcd.h"

#include <cmath>
#include <cstddef>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "line_reader.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/text_format.h"

// The data section is written and read as the in-memory bytes of LidarPoint: this needs a
// little-endian machine (PCD binary data is little-endian in practice: PCL writes host order and
// every platform it runs on is little-endian) and the 5-float layout without padding.
#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "raillomer io/pcd.cc assumes a little-endian target"
#endif

namespace raillomer::io {

namespace {

constexpr std::size_t kFieldCount = 5;
constexpr std::size_t kPointBytes = kFieldCount * sizeof(float);
static_assert(sizeof(LidarPoint) == kPointBytes, "LidarPoint must be 5 packed floats");
static_assert(offsetof(LidarPoint, x) == 0 && offsetof(LidarPoint, y) == 4 && offsetof(LidarPoint, z) == 8 &&
                  offsetof(LidarPoint, intensity) == 12 && offsetof(LidarPoint, time_offset_s) == 16,
              "LidarPoint field order must be x y z intensity time_offset_s");

// PCL's binary writer pads the file after the data with zero bytes up to its memory-map
// granularity (4096 - header size on x86-64 with 4 KiB pages); 64 KiB covers the largest page
// size PCL runs on (ARM64), so PCL-written files read, while other trailing bytes are errors.
constexpr std::size_t kMaxZeroPaddingBytes = 65536;

constexpr const char* kComment = "# .PCD v0.7 - Point Cloud Data file format";
constexpr const char* kFieldNames[kFieldCount] = {"x", "y", "z", "intensity", "t"};

// Reads the text header line by line (comment lines skipped), counting lines for the errors.
class HeaderReader {
 public:
  HeaderReader(std::ifstream& in, const std::string& path) : in_(in), path_(path) {}

  // Reads the next non-comment line, which must start with `key`; returns its other tokens.
  std::vector<std::string> expect(const std::string& key, const std::string& expected_line) {
    std::string s;
    while (true) {
      if (!std::getline(in_, s))
        fail(line_ + 1, "header ends early: the " + key + " line is missing; expected '" + expected_line + "'");
      ++line_;
      if (in_.eof())
        fail(line_, "truncated header: the file ends inside the " + key + " line; expected '" + expected_line +
                        "' and a line end");
      if (!s.empty() && s.back() == '\r') s.pop_back();
      if (s.empty() || s[0] != '#') break;
    }
    line_text_ = s;
    std::vector<std::string_view> parts;
    detail::splitBlanks(s, parts);
    if (parts.empty() || parts[0] != key)
      fail(line_, "bad header line '" + shortened(s) + "'; expected the " + key + " line '" + expected_line +
                      "' (header order: VERSION FIELDS SIZE TYPE COUNT WIDTH HEIGHT VIEWPOINT POINTS DATA)");
    std::vector<std::string> out;
    for (std::size_t i = 1; i < parts.size(); ++i) out.emplace_back(parts[i]);
    return out;
  }

  // Requires the tokens after the key to be exactly `expected`.
  void expectExactly(const std::string& key, const std::vector<std::string>& expected, const std::string& why) {
    std::string expected_line = key;
    for (const auto& e : expected) expected_line += " " + e;
    if (expect(key, expected_line) != expected)
      fail(line_, "wrong " + key + ": found '" + shortened(line_text_) + "', expected '" + expected_line + "' (" +
                      why + ")");
  }

  std::int64_t expectCount(const std::string& key) {
    const auto t = expect(key, key + " <number of points>");
    const auto v = t.size() == 1 ? parseInt64(t[0]) : std::nullopt;
    if (!v || *v < 0)
      fail(line_, "wrong " + key + ": found '" + shortened(line_text_) + "', expected '" + key +
                      " N' with one integer N >= 0");
    return *v;
  }

  [[noreturn]] void fail(long line, const std::string& message) const { throw DataError(path_, line, message); }
  long line() const { return line_; }

 private:
  static std::string shortened(const std::string& s) {
    constexpr std::size_t kShownChars = 80;  // keep messages readable when a binary file is given
    return s.size() <= kShownChars ? s : s.substr(0, kShownChars) + "...";
  }
  std::ifstream& in_;
  const std::string& path_;
  long line_ = 0;
  std::string line_text_;
};

[[noreturn]] void pointError(const std::string& path, std::size_t index, const std::string& message) {
  throw DataError(path, 0, "point " + std::to_string(index) + " (0-based; data byte offset " +
                               std::to_string(index * kPointBytes) + "): " + message);
}

// First problem of a point (empty when it is valid): a non-finite field or a time offset outside
// the frame.
std::string pointProblem(const LidarPoint& p, double duration_s) {
  const float v[kFieldCount] = {p.x, p.y, p.z, p.intensity, p.time_offset_s};
  for (std::size_t f = 0; f < kFieldCount; ++f)
    if (!std::isfinite(v[f]))
      return std::string("field '") + kFieldNames[f] + "' = " + formatDouble(v[f]) + " is not finite; expected a finite float32";
  if (!pcdTimeOffsetInRange(p.time_offset_s, duration_s))
    return "time offset t = " + formatDouble(p.time_offset_s) + " s is outside the frame [0, " +
           formatDouble(duration_s) + "] s; expected 0 <= t <= the frame duration";
  return {};
}

}  // namespace

bool pcdTimeOffsetInRange(float time_offset_s, double duration_s) {
  return time_offset_s >= 0.f && time_offset_s <= static_cast<float>(duration_s);
}

void writePcd(const std::string& path, const std::vector<LidarPoint>& points, double duration_s) {
  if (!std::isfinite(duration_s) || duration_s < 0)
    throw std::invalid_argument("writePcd: " + path + ": frame duration " + formatDouble(duration_s) +
                                " s is not a finite value >= 0");
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::string problem = pointProblem(points[i], duration_s);
    if (!problem.empty()) throw std::invalid_argument("writePcd: " + path + ": point " + std::to_string(i) + ": " + problem);
  }
  const std::string n = std::to_string(points.size());
  std::string header = std::string(kComment) +
                       "\nVERSION 0.7\nFIELDS x y z intensity t\nSIZE 4 4 4 4 4\nTYPE F F F F F\nCOUNT 1 1 1 1 1\n"
                       "WIDTH " + n + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n + "\nDATA binary\n";
  std::ofstream out(path, std::ios::out | std::ios::binary | std::ios::trunc);
  if (!out) throw DataError(path, 0, "cannot create PCD file");
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  out.write(reinterpret_cast<const char*>(points.data()),
            static_cast<std::streamsize>(points.size() * kPointBytes));
  out.close();
  if (!out) throw DataError(path, 0, "write failed (disk full or file removed?)");
}

LidarFrame readPcd(const std::string& path, double t_s, double duration_s) {
  std::ifstream in(path, std::ios::in | std::ios::binary);
  if (!in) throw DataError(path, 0, "cannot open PCD file (missing or unreadable)");
  HeaderReader h(in, path);
  h.expectExactly("VERSION", {"0.7"}, "PCD file format version 0.7");
  h.expectExactly("FIELDS", {"x", "y", "z", "intensity", "t"}, "the fields of io::LidarPoint, t = time offset in s");
  h.expectExactly("SIZE", {"4", "4", "4", "4", "4"}, "every field is a 4-byte float32");
  h.expectExactly("TYPE", {"F", "F", "F", "F", "F"}, "every field is a float (F)");
  h.expectExactly("COUNT", {"1", "1", "1", "1", "1"}, "one value per field");
  const std::int64_t width = h.expectCount("WIDTH");
  h.expectExactly("HEIGHT", {"1"}, "an unorganized cloud: all points in one row of WIDTH points");
  h.expectExactly("VIEWPOINT", {"0", "0", "0", "1", "0", "0", "0"},
                  "points are in the LiDAR frame L, so the viewpoint is the identity");
  const std::int64_t points = h.expectCount("POINTS");
  if (points != width)
    h.fail(h.line(), "POINTS " + std::to_string(points) + " differs from WIDTH " + std::to_string(width) +
                         " x HEIGHT 1; expected POINTS = WIDTH");
  h.expectExactly("DATA", {"binary"}, "the data section is uncompressed binary (ascii and binary_compressed are not read)");

  const std::streamoff data_start = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff data_bytes = in.tellg() - data_start;
  in.seekg(data_start);
  const auto n = static_cast<std::size_t>(points);
  const auto have = static_cast<std::size_t>(data_bytes);
  if (n > have / kPointBytes)  // n * 20 > have, without overflowing n * 20
    pointError(path, have / kPointBytes,
               "truncated data: the file ends after " + std::to_string(have) + " data bytes; expected " +
                   std::to_string(points) + " points x 20 bytes = " + std::to_string(n * kPointBytes) + " bytes");
  const std::size_t extra = have - n * kPointBytes;
  if (extra >= kMaxZeroPaddingBytes)
    pointError(path, n,
               std::to_string(extra) + " bytes after the last point; expected exactly " + std::to_string(points) +
                   " points x 20 bytes = " + std::to_string(n * kPointBytes) + " data bytes (or PCL's zero padding)");

  LidarFrame frame;
  frame.t = t_s;
  frame.duration_s = duration_s;
  frame.points.resize(n);
  in.read(reinterpret_cast<char*>(frame.points.data()), static_cast<std::streamsize>(n * kPointBytes));
  if (static_cast<std::size_t>(in.gcount()) != n * kPointBytes)
    pointError(path, static_cast<std::size_t>(in.gcount()) / kPointBytes, "read failed (file changed while read?)");
  if (extra > 0) {
    std::string padding(extra, '\0');
    in.read(padding.data(), static_cast<std::streamsize>(extra));
    if (padding.find_first_not_of('\0') != std::string::npos)
      pointError(path, n,
                 std::to_string(extra) + " bytes after the last point are not all zero; expected exactly " +
                     std::to_string(points) + " points x 20 bytes = " + std::to_string(n * kPointBytes) +
                     " data bytes (or PCL's zero padding)");
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::string problem = pointProblem(frame.points[i], duration_s);
    if (!problem.empty()) pointError(path, i, problem);
  }
  return frame;
}

}  // namespace raillomer::io
