// Issue 6, Run 1: EuRoC V1_02 real IMU preintegrated over fixed windows (default 1 s) with the
// ground-truth biases, deltas compared with the ground truth (examples/euroc_preintegration_eval.h
// has the method). Prints one row per window and the mean / max errors.
//
//   euroc_preintegration [--imu CSV] [--gt CSV] [--window-s 1.0] [--max-windows N]
//
// Exit: 0 ok, 1 data error (message names the file and line), 2 usage error.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "euroc_preintegration_eval.h"
#include "raillomer/io/euroc.h"

using namespace raillomer;

namespace {

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: euroc_preintegration [--imu CSV] [--gt CSV] [--window-s S (1.0)] [--max-windows N (0 = all)]\n"
               "  --imu  EuRoC imu0/data.csv (default %s/euroc_v102_imu0_first40s/imu0_data.csv)\n"
               "  --gt   EuRoC state_groundtruth_estimate0/data.csv\n"
               "         (default %s/euroc_tum_groundtruth_trajectories/V102_groundtruth.csv)\n",
               RAILLOMER_SHARED_DATA, RAILLOMER_SHARED_DATA);
}

bool parseDouble(const char* s, double* out) {
  char* end = nullptr;
  errno = 0;
  *out = std::strtod(s, &end);
  return errno == 0 && end != s && *end == '\0';
}

bool parseInt(const char* s, int* out) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0' || v < 0 || v > 1000000) return false;
  *out = static_cast<int>(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string imu_path = std::string(RAILLOMER_SHARED_DATA) + "/euroc_v102_imu0_first40s/imu0_data.csv";
  std::string gt_path = std::string(RAILLOMER_SHARED_DATA) + "/euroc_tum_groundtruth_trajectories/V102_groundtruth.csv";
  examples::EurocWindowOptions options;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--help" || arg == "-h") {
      usage(stdout);
      return 0;
    }
    if (a + 1 >= argc) {
      std::fprintf(stderr, "euroc_preintegration: '%s' needs a value (or is unknown)\n", arg.c_str());
      usage(stderr);
      return 2;
    }
    const char* value = argv[++a];
    if (arg == "--imu") {
      imu_path = value;
    } else if (arg == "--gt") {
      gt_path = value;
    } else if (arg == "--window-s") {
      if (!parseDouble(value, &options.window_s) || !(options.window_s > 0.0)) {
        std::fprintf(stderr, "euroc_preintegration: --window-s: expected a number of seconds > 0, got '%s'\n", value);
        return 2;
      }
    } else if (arg == "--max-windows") {
      if (!parseInt(value, &options.max_windows)) {
        std::fprintf(stderr, "euroc_preintegration: --max-windows: expected an integer >= 0, got '%s'\n", value);
        return 2;
      }
    } else {
      std::fprintf(stderr, "euroc_preintegration: unknown option '%s'\n", arg.c_str());
      usage(stderr);
      return 2;
    }
  }

  examples::EurocWindowResult result;
  try {
    const io::EurocImuLog imu = io::readEurocImu(imu_path);
    const io::EurocGroundTruthLog gt = io::readEurocGroundTruthStates(gt_path);
    result = examples::evaluateEurocWindows(imu, gt, options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "euroc_preintegration: %s\n", e.what());
    return 1;
  }
  if (result.windows.empty()) {
    std::fprintf(stderr,
                 "euroc_preintegration: no full %.3f s window where %s overlaps %s (%d skipped for gaps)\n",
                 options.window_s, imu_path.c_str(), gt_path.c_str(), result.skipped_windows);
    return 1;
  }

  std::printf("EuRoC preintegration vs ground truth: window %.3f s, GT biases at window start, g = %.2f m/s^2\n",
              options.window_s, options.params.gravity_mps2);
  std::printf("  imu: %s\n  gt:  %s\n", imu_path.c_str(), gt_path.c_str());
  std::printf("%6s %18s %8s %8s %12s %10s %12s\n", "window", "t_start [s]", "dT [s]", "samples", "rot [deg]",
              "pos [m]", "vel [m/s]");
  for (std::size_t w = 0; w < result.windows.size(); ++w) {
    const auto& e = result.windows[w];
    std::printf("%6zu %18.6f %8.4f %8d %12.6f %10.5f %12.5f\n", w, e.t_start_s, e.dt_s, e.num_samples, e.rot_err_deg,
                e.pos_err_m, e.vel_err_mps);
  }
  std::printf("\n%-10s %8s %12s %12s %10s %10s %12s %12s\n", "summary", "windows", "rot mean", "rot max",
              "pos mean", "pos max", "vel mean", "vel max");
  std::printf("%-10s %8zu %12.6f %12.6f %10.5f %10.5f %12.5f %12.5f\n", "", result.windows.size(),
              result.mean_rot_err_deg, result.max_rot_err_deg, result.mean_pos_err_m, result.max_pos_err_m,
              result.mean_vel_err_mps, result.max_vel_err_mps);
  std::printf("(rot in deg, pos in m, vel in m/s; %d window(s) skipped for data gaps)\n", result.skipped_windows);
  return 0;
}
