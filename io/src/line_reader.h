#pragma once
// Private helpers of the io readers: a line-by-line text file reader that counts lines and
// detects a truncated last line, and field splitting. Not installed.
#include <cstdint>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "raillomer/io/errors.h"

namespace raillomer::io::detail {

class LineReader {
 public:
  // Throws DataError(path, 0, ...) when the file cannot be opened. `what` describes the file
  // in the message (e.g. "IMU file").
  LineReader(std::string path, const std::string& what);

  // Reads the next line (without '\n', and without a '\r' of a CRLF file) into line; false at end
  // of file. Throws DataError when the last line has no end of line (the file was cut short).
  // With allow_unterminated_last_line, such a line is returned instead (for files from others).
  bool next(std::string& line, bool allow_unterminated_last_line = false);

  long lineNumber() const { return line_; }  // 1-based number of the line last returned
  const std::string& path() const { return path_; }
  [[noreturn]] void fail(const std::string& message) const { throw DataError(path_, line_, message); }

 private:
  std::string path_;
  std::ifstream in_;
  long line_ = 0;
};

// Splits on one separator character (CSV): "a,,b" gives three fields, the middle one empty.
void splitChar(std::string_view line, char sep, std::vector<std::string_view>& fields);
// Splits on runs of spaces and tabs; leading and trailing blanks are ignored.
void splitBlanks(std::string_view line, std::vector<std::string_view>& fields);

// Parses field `index` (0-based) of a line as a finite double, or fails with a message naming
// the 1-based column and its name.
double finiteField(const LineReader& r, const std::vector<std::string_view>& fields, std::size_t index,
                   const std::string& column_name);

}  // namespace raillomer::io::detail
