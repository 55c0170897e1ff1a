#pragma once
// ConfigError: a configuration file (estimator YAML, factor settings) is malformed. It names the
// file, the 1-based line, the full key path and what was expected, plus what was found, so that
// a user can go to the line and fix it:
//   my_estimator.yaml:14: key 'factors.gnss_position.noise.sigmas': expected a list of 3
//   finite numbers > 0 (residual dimension of gnss_position is 3), got a list of 2 elements
// line 0 means the problem concerns the whole file (e.g. it cannot be opened); an empty key
// means it is not about one key (e.g. a YAML syntax error). Header-only, no YAML types.
#include <stdexcept>
#include <string>

namespace raillomer {

class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, int line, std::string key, std::string expected, std::string found)
      : std::runtime_error(format(file, line, key, expected, found)),
        file_(std::move(file)),
        line_(line),
        key_(std::move(key)),
        expected_(std::move(expected)),
        found_(std::move(found)) {}

  const std::string& file() const { return file_; }
  int line() const { return line_; }  // 1-based; 0 = the whole file
  const std::string& key() const { return key_; }  // full path, e.g. "solver.threads"; may be empty
  const std::string& expected() const { return expected_; }
  const std::string& found() const { return found_; }

  // "FILE:LINE: key 'a.b.c': expected EXPECTED, got FOUND" (":LINE", "key '...': " and
  // ", got ..." are left out when line is 0, key is empty or found is empty).
  static std::string format(const std::string& file, int line, const std::string& key, const std::string& expected,
                            const std::string& found) {
    std::string m = file;
    if (line > 0) m += ":" + std::to_string(line);
    m += ": ";
    if (!key.empty()) m += "key '" + key + "': ";
    m += "expected " + expected;
    if (!found.empty()) m += ", got " + found;
    return m;
  }

 private:
  std::string file_;
  int line_;
  std::string key_;
  std::string expected_;
  std::string found_;
};

}  // namespace raillomer
