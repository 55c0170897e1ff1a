#pragma once
// Exact, locale-independent number formatting and strict parsing shared by the io writers and
// readers (dataset folders, TUM trajectories, calibration YAML).
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace raillomer::io {

// Shortest decimal text that parses back to exactly x (std::to_chars round-trip guarantee).
std::string formatDouble(double x);
// Seconds with exactly 9 decimals, e.g. "12.000000001"; exact for |t| < 9e9 s.
std::string formatSeconds9(double t_s);
// Nearest integer nanoseconds of t_s (llround(t_s * 1e9)); throws std::invalid_argument for
// non-finite or out-of-range t.
std::int64_t secondsToNs(double t_s);
inline double nsToSeconds(std::int64_t t_ns) { return static_cast<double>(t_ns) / 1e9; }

// Whole-field parses: nullopt unless the entire field (no spaces, no '+') is a number.
// parseDouble accepts "nan"/"inf" (callers check finiteness to give a precise message).
std::optional<double> parseDouble(std::string_view field);
std::optional<std::int64_t> parseInt64(std::string_view field);
// Parses 9-decimal style seconds "S.FFFFFFFFF" exactly into integer nanoseconds (any number of
// decimals up to 9; more decimals than 9 are rejected). nullopt on anything else.
std::optional<std::int64_t> parseSecondsToNs(std::string_view field);

}  // namespace raillomer::io
