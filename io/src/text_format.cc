#include "raillomer/io/text_format.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <system_error>

namespace raillomer::io {

std::string formatDouble(double x) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), x);
  if (res.ec != std::errc()) throw std::invalid_argument("formatDouble: to_chars failed");
  return std::string(buf, res.ptr);
}

std::int64_t secondsToNs(double t_s) {
  // 9.2e9 s is the int64 nanosecond range; beyond it llround is undefined.
  constexpr double kMaxAbsSeconds = 9.2e9;
  if (!std::isfinite(t_s) || std::fabs(t_s) > kMaxAbsSeconds)
    throw std::invalid_argument("time " + formatDouble(t_s) + " s is not finite or out of range");
  return static_cast<std::int64_t>(std::llround(t_s * 1e9));
}

std::string formatSeconds9(double t_s) {
  const std::int64_t ns = secondsToNs(t_s);
  const std::int64_t abs_ns = ns < 0 ? -ns : ns;
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%s%lld.%09lld", ns < 0 ? "-" : "",
                static_cast<long long>(abs_ns / 1000000000LL),
                static_cast<long long>(abs_ns % 1000000000LL));
  return buf;
}

std::optional<double> parseDouble(std::string_view field) {
  if (field.empty()) return std::nullopt;
  double value = 0.0;
  const auto res = std::from_chars(field.data(), field.data() + field.size(), value);
  if (res.ec != std::errc() || res.ptr != field.data() + field.size()) return std::nullopt;
  return value;
}

std::optional<std::int64_t> parseInt64(std::string_view field) {
  if (field.empty()) return std::nullopt;
  std::int64_t value = 0;
  const auto res = std::from_chars(field.data(), field.data() + field.size(), value);
  if (res.ec != std::errc() || res.ptr != field.data() + field.size()) return std::nullopt;
  return value;
}

std::optional<std::int64_t> parseSecondsToNs(std::string_view field) {
  bool negative = false;
  if (!field.empty() && field.front() == '-') {
    negative = true;
    field.remove_prefix(1);
  }
  const auto dot = field.find('.');
  const std::string_view whole = field.substr(0, dot);
  std::string_view frac = dot == std::string_view::npos ? std::string_view() : field.substr(dot + 1);
  if (whole.empty() || frac.size() > 9) return std::nullopt;
  if (dot != std::string_view::npos && frac.empty()) return std::nullopt;
  for (char c : whole)
    if (c < '0' || c > '9') return std::nullopt;
  for (char c : frac)
    if (c < '0' || c > '9') return std::nullopt;
  const auto s = parseInt64(whole);
  if (!s || *s > 9200000000LL) return std::nullopt;
  std::int64_t f = 0;
  for (std::size_t i = 0; i < 9; ++i) f = f * 10 + (i < frac.size() ? frac[i] - '0' : 0);
  const std::int64_t ns = *s * 1000000000LL + f;
  return negative ? -ns : ns;
}

}  // namespace raillomer::io
