#pragma once
// Helpers shared by the simulator tests: preset loading and small scenario edits.
#include <string>

#include "raillomer/sim/scenario.h"

namespace raillomer::sim::test {

inline std::string presetPath(const std::string& name) {
  return resolveScenarioPath(name, defaultConfigDir());
}

inline Scenario loadPreset(const std::string& name) { return loadScenario(presetPath(name)); }

// Switches every sensor error off (ideal IMU, odometer and GNSS).
inline void makeNoiseless(Scenario& sc) {
  ImuModelConfig& imu = sc.rig.imu;
  imu.gyro_noise_density = imu.accel_noise_density = 0.0;
  imu.gyro_bias_random_walk = imu.accel_bias_random_walk = 0.0;
  imu.gyro_bias_initial_sigma = imu.accel_bias_initial_sigma = 0.0;
}

}  // namespace raillomer::sim::test
