#pragma once
// Where the tests find ../shared/data: the RAILLOMER_SHARED_DATA environment variable (set by
// ctest from the CMake cache variable of the same name).
#include <cstdlib>
#include <string>

namespace raillomer::test {

inline std::string sharedDataRoot() {
  const char* env = std::getenv("RAILLOMER_SHARED_DATA");
  return env ? std::string(env) : std::string();
}

// Path of a file or folder below the data root, e.g. dataPath("euroc_v102_imu0_first40s/imu0_data.csv").
inline std::string dataPath(const std::string& relative) { return sharedDataRoot() + "/" + relative; }

}  // namespace raillomer::test
