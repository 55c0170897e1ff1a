#pragma once
// Errors on bad input data: every DataError names the file, the 1-based line (0 when the
// problem concerns the whole file, e.g. a missing file), optionally a key or column, and what
// was expected, so that a user can find and fix the offending line.
#include <stdexcept>
#include <string>

namespace raillomer::io {

class DataError : public std::runtime_error {
 public:
  // what() reads "FILE:LINE: MESSAGE" (or "FILE: MESSAGE" when line is 0).
  DataError(const std::string& file, long line, const std::string& message);

  const std::string& file() const { return file_; }
  long line() const { return line_; }        // 1-based, 0 = whole file
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  long line_;
  std::string message_;
};

}  // namespace raillomer::io
