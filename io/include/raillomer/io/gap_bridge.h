#pragma once
// Cubic Hermite bridges across gaps in an IMU or odometer stream.
//
// Where a stream lost samples over a span (KITTI's filled-in OXTS frames, which are masked: they
// are interpolations, not measurements), a preintegration would cross the span in one trapezoid
// step between the measured samples around it: a straight line through the rates. Through a turn
// the yaw rate rises and falls inside such a span, and the straight line misses the peak (KITTI
// drive 0027, frames 2115-2129: 1.6 s, the line gives 41.7 deg of a 52.6 deg heading change).
// A cubic Hermite through the two end values with the slopes of the measured neighbours (the
// one-sided difference of the last two samples before the gap and of the first two after it)
// follows a smooth signal's curvature: it is exact for a linear signal and, on a smooth bump,
// cuts the integral error by the slopes' information.
//
// The bridge inserts synthetic samples every <= step_s across every gap longer than max_step_s.
// The gyro channels and the odometer speed take the Hermite; the accelerometer channels, by
// default, the straight line: the specific force of a vehicle body at 10 Hz is dominated by
// vibration, so the difference of two neighbouring samples is noise, not a slope (KITTI 0027:
// Hermite accelerometers raise the 3-D error with a fix every 10 s from 0.35 to 0.41 m, where
// the Hermite gyro alone lowers it from 0.38 to 0.35 m). The samples are not measurements: the
// counts come back so that callers can say how much of the stream they made up. Where a gap has
// only the end sample on one side, that end takes the secant slope (the straight line).
#include <vector>

#include "raillomer/io/messages.h"

namespace raillomer::io {

struct GapBridgeOptions {
  double max_step_s = 0.15;  // a step longer than this is a gap (KITTI: stamps 0.08-0.12 s apart)
  double step_s = 0.1;       // spacing of the synthetic samples, at most
  // Measured samples on each side whose least-squares line gives the end slope. 2, the one-sided
  // difference, is the slope half a step before the end; more samples average noise but give the
  // slope further back, biased where the signal bends (the yaw rate rising into a turn).
  int slope_samples = 2;
  bool hermite_accel = false;  // true: the accelerometer channels take the Hermite too
};

struct GapBridgeReport {
  int gaps = 0;               // gaps bridged
  int samples_added = 0;      // synthetic samples inserted
  double bridged_s = 0.0;     // total duration of the gaps
};

// Throws std::invalid_argument when the stamps are not strictly increasing (naming the index and
// the times) or the options are not positive with max_step_s >= step_s.
std::vector<ImuSample> bridgeImuGaps(const std::vector<ImuSample>& samples, const GapBridgeOptions& options,
                                     GapBridgeReport* report = nullptr);
std::vector<OdometerSample> bridgeOdometerGaps(const std::vector<OdometerSample>& samples,
                                               const GapBridgeOptions& options, GapBridgeReport* report = nullptr);

}  // namespace raillomer::io
