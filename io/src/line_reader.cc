#include "line_reader.h"

#include <cmath>

#include "raillomer/io/text_format.h"

namespace raillomer::io::detail {

LineReader::LineReader(std::string path, const std::string& what) : path_(std::move(path)), in_(path_) {
  if (!in_) throw DataError(path_, 0, "cannot open " + what + " (missing or unreadable)");
}

bool LineReader::next(std::string& line, bool allow_unterminated_last_line) {
  if (!std::getline(in_, line)) return false;
  ++line_;
  if (in_.eof() && !allow_unterminated_last_line)
    fail("truncated line: the file ends without an end of line; expected a complete line "
         "ending in '\\n' (was the file cut short?)");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

void splitChar(std::string_view line, char sep, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t pos = line.find(sep, start);
    if (pos == std::string_view::npos) {
      fields.push_back(line.substr(start));
      return;
    }
    fields.push_back(line.substr(start, pos - start));
    start = pos + 1;
  }
}

void splitBlanks(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i >= line.size()) break;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    fields.push_back(line.substr(i, j - i));
    i = j;
  }
}

double finiteField(const LineReader& r, const std::vector<std::string_view>& fields, std::size_t index,
                   const std::string& column_name) {
  const std::string col = "column " + std::to_string(index + 1) + " (" + column_name + ")";
  const auto v = parseDouble(fields[index]);
  if (!v) r.fail(col + ": '" + std::string(fields[index]) + "' is not a number; expected a decimal number");
  if (!std::isfinite(*v)) r.fail(col + ": value '" + std::string(fields[index]) + "' is not finite; expected a finite number");
  return *v;
}

}  // namespace raillomer::io::detail
