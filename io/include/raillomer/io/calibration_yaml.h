#pragma once
// calibration.yaml of a dataset folder: every field of io::Calibration, units in the key names
// (layout in docs/DATASET.md). Reading is strict: an unknown, missing, wrongly typed or
// out-of-range key throws DataError naming the file, the line and the key; nothing defaults.
#include <string>

#include "raillomer/io/calibration.h"

namespace raillomer::io {

// Writes calib to path (numbers in shortest exact form, so a read returns identical doubles;
// rotations go through a quaternion, which round-trips to about 1e-16). Throws DataError when
// the file cannot be written, std::invalid_argument when a value is not finite.
void writeCalibrationYaml(const std::string& path, const Calibration& calib);

// Reads and validates path. Throws DataError (file, line, key, expectation) on any problem.
Calibration readCalibrationYaml(const std::string& path);

}  // namespace raillomer::io
