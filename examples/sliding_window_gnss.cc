// Composing a graph by hand: poses along a curved track, relative-pose (odometry-like) factors
// between consecutive poses and GNSS fixes with an antenna lever arm, run through the sliding
// window with Schur marginalization. Prints the position and rotation error against truth.
//
// The estimator settings (window, solver, noise models, robust kernel, lever arm) come from a
// YAML file checked against the factor registry: config/examples/sliding_window_gnss.yaml.
//
//   sliding_window_gnss [--config FILE] [--poses N] [--seed S]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>

#include "raillomer/factors/between_pose.h"
#include "raillomer/factors/gnss_position.h"
#include "raillomer/factors/register_all.h"
#include "raillomer/graph/estimator_config.h"
#include "raillomer/graph/linear_factor.h"
#include "raillomer/graph/sliding_window.h"
#include "raillomer/graph/so3.h"

using namespace raillomer;

namespace {
const char* stringArg(int argc, char** argv, const char* name, const char* fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], name) == 0) return argv[i + 1];
  return fallback;
}
int intArg(int argc, char** argv, const char* name, int fallback) {
  const char* v = stringArg(argc, argv, name, nullptr);
  return v ? std::atoi(v) : fallback;
}
}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0) {
      std::printf("usage: sliding_window_gnss [--config FILE] [--poses N (200)] [--seed S (1)]\n"
                  "  default config: %s/examples/sliding_window_gnss.yaml\n", RAILLOMER_CONFIG_DIR);
      return 0;
    }
  }
  const std::string default_config = std::string(RAILLOMER_CONFIG_DIR) + "/examples/sliding_window_gnss.yaml";
  const std::string config_path = stringArg(argc, argv, "--config", default_config.c_str());
  const int poses = intArg(argc, argv, "--poses", 200);
  const int seed = intArg(argc, argv, "--seed", 1);
  if (poses < 2) {
    std::fprintf(stderr, "sliding_window_gnss: --poses must be >= 2\n");
    return 2;
  }
  FactorRegistry registry;
  factors::registerAll(registry);
  EstimatorConfig config;
  try {
    config = loadEstimatorConfig(config_path, registry);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "sliding_window_gnss: %s\n", e.what());
    return 2;
  }
  if (!config.enabled("gnss_position") || !config.enabled("between_pose")) {
    std::fprintf(stderr, "sliding_window_gnss: %s must enable gnss_position and between_pose\n", config_path.c_str());
    return 2;
  }
  const FamilyConfig& gnss = config.family("gnss_position");
  const FamilyConfig& between = config.family("between_pose");
  const int window_size = config.window_size;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);

  // Truth: 10 m between poses along a 600 m radius curve with a 1 % grade and 50 mrad cant.
  const double step = 10.0;
  const double radius = 600.0;
  std::vector<Eigen::Isometry3d> truth(poses);
  for (int i = 0; i < poses; ++i) {
    const double yaw = step * i / radius;
    truth[i].setIdentity();
    truth[i].linear() = so3::exp<double>(Eigen::Vector3d(0.0, 0.0, yaw)) *
                        so3::exp<double>(Eigen::Vector3d(0.05, -0.01, 0.0));
    truth[i].translation() = Eigen::Vector3d(radius * std::sin(yaw), radius * (1.0 - std::cos(yaw)), 0.01 * step * i);
  }

  // Simulated sensors: relative poses with 2 cm / 0.05 deg noise, GNSS every 5th pose with
  // 1.5 m / 3 m; the estimator's models come from the config.
  const Eigen::Vector3d lever = gnss.paramVector("lever_arm_m");
  const Eigen::VectorXd odo_sigma = (Eigen::VectorXd(6) << 0.02, 0.02, 0.02, 8.7e-4, 8.7e-4, 8.7e-4).finished();
  const Eigen::Vector3d gnss_sigma(1.5, 1.5, 3.0);

  SlidingWindowOptions opts;
  opts.max_keyframes = window_size;
  opts.solver = config.solver;
  opts.marginalization.first_estimate_jacobians = config.first_estimate_jacobians;
  SlidingWindow window(opts);

  double sum_sq = 0.0, max_err = 0.0, max_rot_deg = 0.0;
  int evaluated = 0, gnss_used = 0;
  Eigen::Isometry3d estimate = truth[0];
  auto record = [&](int id) {
    const Eigen::Isometry3d T = window.values().pose(X(id));
    const double e = (T.translation() - truth[id].translation()).norm();
    const double r = so3::log<double>(Eigen::Matrix3d(truth[id].rotation().transpose() * T.rotation())).norm();
    sum_sq += e * e;
    max_err = std::max(max_err, e);
    max_rot_deg = std::max(max_rot_deg, r * 180.0 / M_PI);
    ++evaluated;
  };

  for (int i = 0; i < poses; ++i) {
    if (i == 0) {
      estimate = truth[0];
      estimate.translation() += Eigen::Vector3d(2.0, -1.0, 0.5);  // a rough first guess
    }
    window.addVariable(X(i), poseToAmbient(estimate), manifolds::pose());
    window.addState(i, {X(i)});
    if (i == 0) {
      // Initial attitude known to 1 deg (e.g. from a static alignment), position to 5 m.
      const Eigen::VectorXd s = (Eigen::VectorXd(6) << 5.0, 5.0, 5.0, 0.017, 0.017, 0.017).finished();
      window.addFactor(std::make_shared<LinearFactor>("pose_prior", std::vector<Key>{X(0)},
                                                      std::vector<ManifoldPtr>{manifolds::pose()},
                                                      std::vector<Eigen::VectorXd>{poseToAmbient(estimate)},
                                                      Eigen::MatrixXd(s.cwiseInverse().asDiagonal()),
                                                      Eigen::VectorXd::Zero(6), false));
    } else {
      Eigen::Isometry3d noise = Eigen::Isometry3d::Identity();
      noise.translation() = Eigen::Vector3d(odo_sigma[0] * n(rng), odo_sigma[1] * n(rng), odo_sigma[2] * n(rng));
      noise.linear() = so3::exp<double>(Eigen::Vector3d(odo_sigma[3] * n(rng), odo_sigma[4] * n(rng), odo_sigma[5] * n(rng)));
      const Eigen::Isometry3d meas = truth[i - 1].inverse() * truth[i] * noise;
      window.addFactor(std::make_shared<factors::BetweenPoseFactor>(X(i - 1), X(i), meas, between.noise, between.robust));
    }
    if (i % 5 == 0) {
      const Eigen::Vector3d z =
          truth[i] * lever + Eigen::Vector3d(gnss_sigma[0] * n(rng), gnss_sigma[1] * n(rng), gnss_sigma[2] * n(rng));
      window.addFactor(std::make_shared<factors::GnssPositionFactor>(X(i), z, lever, gnss.noise, gnss.robust));
      ++gnss_used;
    }
    const SolveSummary s = window.optimize();
    if (!s.usable) {
      std::fprintf(stderr, "sliding_window_gnss: solve failed at pose %d: %s\n", i, s.termination.c_str());
      return 1;
    }
    if (window.needsMarginalization()) {
      record(static_cast<int>(window.stateIds().front()));
      window.marginalizeOldest();
    }
    // Predict the next pose from the newest estimate and the next relative motion's nominal value.
    if (i + 1 < poses) estimate = window.values().pose(X(i)) * (truth[i].inverse() * truth[i + 1]);
  }
  for (auto id : window.stateIds()) record(static_cast<int>(id));

  std::printf("sliding_window_gnss: %s\n  %d poses, %.0f m, window %d, %d GNSS fixes, seed %d\n",
              config_path.c_str(), poses, step * (poses - 1), window_size, gnss_used, seed);
  std::printf("  position error RMSE %.3f m, MAX %.3f m; rotation error MAX %.3f deg (%d poses)\n",
              std::sqrt(sum_sq / evaluated), max_err, max_rot_deg, evaluated);
  std::printf("  last prior: %d rows over %zu blocks\n", window.lastPrior() ? window.lastPrior()->residualDim() : 0,
              window.lastPrior() ? window.lastPrior()->keys().size() : size_t{0});
  return 0;
}
