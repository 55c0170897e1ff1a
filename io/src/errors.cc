#include "raillomer/io/errors.h"

namespace raillomer::io {

namespace {
std::string compose(const std::string& file, long line, const std::string& message) {
  if (line > 0) return file + ":" + std::to_string(line) + ": " + message;
  return file + ": " + message;
}
}  // namespace

DataError::DataError(const std::string& file, long line, const std::string& message)
    : std::runtime_error(compose(file, line, message)), file_(file), line_(line), message_(message) {}

}  // namespace raillomer::io
