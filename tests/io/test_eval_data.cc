// Evaluation on real ground truths (EuRoC V1_02, TUM fr1_xyz, fr2_desk): an "estimate" made by
// moving the ground truth by a known SE(3)/Sim(3) and adding known Gaussian noise (fixed seed)
// must give back the transform and the noise level.
#include <cmath>
#include <random>

#include "data_path.h"
#include "io_test_util.h"
#include "raillomer/eval/metrics.h"
#include "raillomer/io/text_format.h"
#include "raillomer/io/tum.h"
#include "raillomer_catch.h"

using namespace raillomer;

namespace {

struct Trajectory {
  const char* name;
  std::vector<io::StampedPose> poses;
};

std::vector<Trajectory> loadAll() {
  const std::string dir = "euroc_tum_groundtruth_trajectories/";
  io::TumReadOptions drop;
  drop.drop_duplicate_times = true;  // fr2_desk has one duplicated time (line 10863)
  std::vector<long> dropped;
  std::vector<Trajectory> out;
  out.push_back({"V102", io::readEurocPoses(test::dataPath(dir + "V102_groundtruth.csv"))});
  out.push_back({"fr1_xyz", io::readTum(test::dataPath(dir + "freiburg1_xyz-groundtruth.txt"))});
  out.push_back({"fr2_desk", io::readTum(test::dataPath(dir + "fr2_desk_groundtruth.txt"), drop, &dropped)});
  REQUIRE(dropped == std::vector<long>{10863});
  return out;
}

// est = s * R * gt + t (positions), R * q (orientations), written to and read back from a TUM
// file so that the whole file path is exercised.
std::vector<io::StampedPose> transformed(const std::vector<io::StampedPose>& gt, const Eigen::Matrix3d& R,
                                         const Eigen::Vector3d& t, double s, double sigma_m, std::uint64_t seed,
                                         const std::string& tum_path) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  std::vector<io::StampedPose> est = gt;
  for (auto& p : est) {
    p.p = s * (R * p.p) + t;
    if (sigma_m > 0) p.p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    p.q = (Eigen::Quaterniond(R) * p.q).normalized();
  }
  io::writeTum(tum_path, est);
  return io::readTum(tum_path);
}

}  // namespace

TEST_CASE("real ground-truth files load with the row counts of SOURCE.md", "[eval][data]") {
  const auto all = loadAll();
  CHECK(all[0].poses.size() == 16702);          // SOURCE.md: 16702 rows at 200 Hz
  CHECK(all[1].poses.size() == 3000);           // SOURCE.md: 3000 poses
  CHECK(all[2].poses.size() == 20957 - 1);      // SOURCE.md: 20957 poses, one duplicate dropped
  // SOURCE.md: V102 starts at 1403715524907143168 ns; lasts about 83.5 s.
  CHECK(all[0].poses.front().t == io::nsToSeconds(1403715524907143168LL));
  CHECK(all[0].poses.back().t - all[0].poses.front().t == Approx(83.5).margin(0.1));
  CHECK(all[1].poses.back().t - all[1].poses.front().t == Approx(30.1).margin(0.1));
  CHECK(all[2].poses.back().t - all[2].poses.front().t == Approx(99.4).margin(0.1));
}

TEST_CASE("evaluation recovers a known SE(3) and Sim(3) from real trajectories to 1e-9", "[eval][data]") {
  test::ScratchDir dir("eval_data_exact");
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  const Eigen::Vector3d t(12.5, -7.25, 3.0);
  for (const auto& traj : loadAll()) {
    INFO(traj.name);
    for (const double s : {1.0, 2.5}) {
      const auto est = transformed(traj.poses, R, t, s, 0.0, 1, dir.file("est.tum"));
      const auto mode = s == 1.0 ? eval::AlignMode::kSE3 : eval::AlignMode::kSim3;
      const auto r = eval::computeAte(est, traj.poses, mode);
      CHECK(r.association.pairs.size() == traj.poses.size());
      // The alignment maps the estimate back: R_a = R^T, s_a = 1/s, t_a = -R^T t / s.
      // Coordinates of <= 30 m and 17-digit files: errors ~1e-14; 1e-9 is the requirement.
      CHECK((r.alignment.R - R.transpose()).cwiseAbs().maxCoeff() < 1e-9);
      CHECK(std::fabs(r.alignment.scale - 1.0 / s) < 1e-9);
      CHECK((r.alignment.t + R.transpose() * t / s).cwiseAbs().maxCoeff() < 1e-9);
      CHECK(r.translation_m.max < 1e-9);
      CHECK(r.rotation_deg.max < 1e-6);  // acos-free angle from 1e-16 quaternion differences
    }
  }
}

TEST_CASE("ATE RMSE of a noisy estimate of a real trajectory matches sqrt(3) sigma", "[eval][data]") {
  test::ScratchDir dir("eval_data_noise");
  const Eigen::Matrix3d R = Eigen::AngleAxisd(-1.1, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(-3.0, 40.0, 1.5);
  constexpr double kSigmaM = 0.01;  // 1 cm per axis
  for (const auto& traj : loadAll()) {
    INFO(traj.name);
    const auto est = transformed(traj.poses, R, t, 1.0, kSigmaM, 77, dir.file("est.tum"));
    const auto r = eval::computeAte(est, traj.poses, eval::AlignMode::kSE3);
    // RMSE^2 is the mean of N squared 3-D Gaussian errors: E = 3 sigma^2 (1 - 6 / 3N, the 6 DoF
    // absorbed by the alignment, < 0.1 % here), relative std sqrt(2 / 3N), so RMSE has relative
    // std 1 / sqrt(6N): 0.75 % for the smallest N = 3000. 3 % is 4 standard deviations.
    CHECK(r.translation_m.rmse == Approx(std::sqrt(3.0) * kSigmaM).epsilon(0.03));
    // Mean of a Maxwell (chi with 3 DoF) distribution: 2 sqrt(2/pi) sigma.
    CHECK(r.translation_m.mean == Approx(2.0 * std::sqrt(2.0 / M_PI) * kSigmaM).epsilon(0.03));
    // The transform is still recovered, to the noise level over N points (sigma/sqrt(N) ~ 2e-4 m
    // in translation for N = 3000, over a spread of ~0.3 m: rotation ~1e-3 rad; 1e-2 bounds it).
    CHECK((r.alignment.R - R.transpose()).cwiseAbs().maxCoeff() < 1e-2);
  }
}
