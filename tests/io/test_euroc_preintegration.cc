// Issue 6, Run 1: the real EuRoC V1_02 IMU preintegrated over 1 s windows with the ground-truth
// biases (factors::PreintegratedImuOdom, IMU only) matches the ground-truth deltas to the issue's
// targets. The method is in examples/euroc_preintegration_eval.h (shared with the program).

#include "data_path.h"
#include "euroc_preintegration_eval.h"
#include "raillomer/io/euroc.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

using namespace raillomer;

namespace {
const char* kEurocImu = "euroc_v102_imu0_first40s/imu0_data.csv";
const char* kEurocGt = "euroc_tum_groundtruth_trajectories/V102_groundtruth.csv";
}  // namespace

namespace {
examples::EurocWindowResult allWindowsWithGtBias() {
  const auto imu = io::readEurocImu(test::dataPath(kEurocImu));
  const auto gt = io::readEurocGroundTruthStates(test::dataPath(kEurocGt));
  examples::EurocWindowOptions options;  // 1 s windows, g = 9.81 m/s^2, GT biases at window start
  return examples::evaluateEurocWindows(imu, gt, options);
}
}  // namespace

TEST_CASE("EuRoC V1_02: 38 full 1 s windows of 201 IMU samples, none skipped", "[io][data][preintegration]") {
  const auto result = allWindowsWithGtBias();
  // SOURCE.md: the IMU spans 1403715523.912 -> 1403715563.902 s at exactly 5 ms and the GT starts
  // at 1403715524.907 s, so the overlap is 38.99 s: 38 full 1 s windows, none with a gap.
  REQUIRE(result.windows.size() == 38);
  CHECK(result.skipped_windows == 0);
  for (const auto& w : result.windows) {
    CHECK(w.num_samples == 201);                 // 200 steps of 5 ms
    CHECK(w.dt_s == Approx(1.0).margin(1e-6));   // stamps are exact to 10 us (SOURCE.md); 1 us margin
  }
}

TEST_CASE("EuRoC V1_02: 1 s preintegration with GT biases meets the issue-6 position target",
          "[io][data][preintegration]") {
  const auto result = allWindowsWithGtBias();
  REQUIRE_FALSE(result.windows.empty());
  INFO("position mean " << result.mean_pos_err_m << " m, max " << result.max_pos_err_m << " m");
  // Issue 6 target (not tuned): mean position error <= 6 cm per 1 s window.
  CHECK(result.mean_pos_err_m <= 0.06);
}

// The rotation target (mean <= 0.005 deg per 1 s window) is NOT met on this data
// (0.086 deg mean): it is reported, with the analysis of why, in benchmarks/RESULTS.md and left
// open in the tracker rather than asserted here with a widened tolerance or an expected failure.

TEST_CASE("EuRoC V1_02: without the GT gyro bias the 1 s rotation delta is off by degrees", "[io][data][preintegration]") {
  // The comparison must be sensitive to the bias: SOURCE.md measured 4.4 deg without it. |b_w| is
  // ~0.078 rad/s = 4.5 deg/s (GT rows), so over 1 s any error below 1 deg would mean the
  // comparison ignores the bias; the position error also grows (b_a ~ 0.14 m/s^2 gives ~7 cm
  // alone over 1 s, on top of the rotation error tilting gravity).
  const auto imu = io::readEurocImu(test::dataPath(kEurocImu));
  const auto gt = io::readEurocGroundTruthStates(test::dataPath(kEurocGt));
  examples::EurocWindowOptions options;
  options.use_gt_bias = false;
  options.max_windows = 10;  // enough to average; the bias is nearly constant
  const auto result = examples::evaluateEurocWindows(imu, gt, options);
  REQUIRE(result.windows.size() == 10);
  INFO("rotation mean " << result.mean_rot_err_deg << " deg; position mean " << result.mean_pos_err_m << " m");
  CHECK(result.mean_rot_err_deg > 1.0);
  CHECK(result.mean_pos_err_m > 0.06);
}
