#pragma once
// A time-ordered source of sensor messages: implemented by the dataset reader (io/) and by the
// simulator (sim/), consumed by the pipelines. Messages come in non-decreasing time; a stream
// holds only a bounded look-ahead, so a 25 km sequence streams in bounded memory.
#include <optional>

#include "raillomer/io/calibration.h"
#include "raillomer/io/errors.h"
#include "raillomer/io/messages.h"

namespace raillomer::io {

class SensorStream {
 public:
  virtual ~SensorStream() = default;
  // The next message in time order, or nullopt at the end. Throws DataError on bad input.
  virtual std::optional<SensorMessage> next() = 0;
  // The rig: mountings, noise densities, rates, clock offsets.
  virtual const Calibration& calibration() const = 0;
};

// A source of ground truth (exact in simulation, a reference trajectory in recordings).
class GroundTruthSource {
 public:
  virtual ~GroundTruthSource() = default;
  virtual std::optional<GroundTruthState> next() = 0;
};

}  // namespace raillomer::io
