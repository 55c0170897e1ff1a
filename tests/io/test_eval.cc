// raillomer::eval on synthetic trajectories (no data): Umeyama, association, ATE and RPE
// statistics against values computed by hand, and the gnuplot plots.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "io_test_util.h"
#include "raillomer/eval/metrics.h"
#include "raillomer/eval/plot.h"
#include "raillomer_catch.h"

using namespace raillomer;

namespace {

Eigen::Matrix3d randomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Eigen::Quaterniond(Eigen::Vector4d(g(rng), g(rng), g(rng), g(rng)).normalized()).toRotationMatrix();
}

// A 3-D helix-like trajectory with times 0.1 s apart, orientation following the path.
std::vector<io::StampedPose> helix(int n, double step_m = 1.0) {
  std::vector<io::StampedPose> out;
  for (int i = 0; i < n; ++i) {
    const double s = i * step_m;
    io::StampedPose p;
    p.t = 10.0 + 0.1 * i;
    p.p = Eigen::Vector3d(50.0 * std::cos(s / 50.0), 50.0 * std::sin(s / 50.0), 0.02 * s);
    p.q = Eigen::Quaterniond(Eigen::AngleAxisd(s / 50.0 + M_PI / 2, Eigen::Vector3d::UnitZ()));
    out.push_back(p);
  }
  return out;
}

double cost(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, const Eigen::Matrix3d& R) {
  // Optimal translation for a given R: align the centroids.
  const Eigen::Vector3d t = dst.rowwise().mean() - R * src.rowwise().mean();
  return ((R * src).colwise() + t - dst).squaredNorm();
}

}  // namespace

TEST_CASE("Umeyama recovers a known SE(3) and Sim(3) exactly on noise-free points", "[eval]") {
  std::mt19937_64 rng(31);
  std::normal_distribution<double> g(0.0, 10.0);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Matrix3Xd src(3, 50);
    for (int k = 0; k < 50; ++k) src.col(k) = Eigen::Vector3d(g(rng), g(rng), g(rng));
    const Eigen::Matrix3d R = randomRotation(rng);
    const Eigen::Vector3d t(g(rng), g(rng), g(rng));
    const double s = 0.1 + 5.0 * std::fabs(g(rng)) / 10.0;
    const Eigen::Matrix3Xd dst_se3 = (R * src).colwise() + t;
    const Eigen::Matrix3Xd dst_sim3 = ((s * R) * src).colwise() + t;
    // Double precision on coordinates of ~10 m: the closed form is exact to ~1e-14; 1e-10 bounds it.
    const auto a = eval::umeyama(src, dst_se3, eval::AlignMode::kSE3);
    CHECK((a.R - R).cwiseAbs().maxCoeff() < 1e-10);
    CHECK((a.t - t).cwiseAbs().maxCoeff() < 1e-10);
    CHECK(a.scale == 1.0);
    CHECK_FALSE(a.degenerate);
    const auto b = eval::umeyama(src, dst_sim3, eval::AlignMode::kSim3);
    CHECK((b.R - R).cwiseAbs().maxCoeff() < 1e-10);
    CHECK((b.t - t).cwiseAbs().maxCoeff() < 1e-10);
    CHECK(std::fabs(b.scale - s) < 1e-10);
    const auto none = eval::umeyama(src, dst_se3, eval::AlignMode::kNone);
    CHECK(none.R == Eigen::Matrix3d::Identity());
  }
}

TEST_CASE("the 4-DoF alignment recovers yaw and translation, also on a straight line", "[eval]") {
  std::mt19937_64 rng(33);
  std::normal_distribution<double> g(0.0, 10.0);
  std::uniform_real_distribution<double> u(-3.1, 3.1);
  for (int trial = 0; trial < 20; ++trial) {
    // A straight, slightly climbing line (SE(3) leaves the roll about it free; yaw is determined).
    Eigen::Matrix3Xd src(3, 40);
    const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), 0.1 * g(rng)).normalized();
    for (int k = 0; k < 40; ++k) src.col(k) = (5.0 * k) * dir;
    const double yaw = u(rng);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d t(g(rng), g(rng), g(rng));
    const Eigen::Matrix3Xd dst = (R * src).colwise() + t;
    // Exact data, coordinates <= ~250 m: closed form exact to ~1e-13; 1e-9 bounds it.
    const auto a = eval::umeyama(src, dst, eval::AlignMode::kYaw);
    CHECK((a.R - R).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((a.t - t).cwiseAbs().maxCoeff() < 1e-9);
    CHECK_FALSE(a.degenerate);
    CHECK((a.R.col(2) - Eigen::Vector3d::UnitZ()).norm() < 1e-15);  // a rotation about z only
  }
  // Purely vertical motion has no horizontal spread: the yaw is undetermined.
  Eigen::Matrix3Xd up(3, 5);
  for (int k = 0; k < 5; ++k) up.col(k) = Eigen::Vector3d(0.0, 0.0, k);
  CHECK(eval::umeyama(up, up, eval::AlignMode::kYaw).degenerate);
}

TEST_CASE("Umeyama never returns a reflection: det(R) = +1 and R is the best proper rotation", "[eval]") {
  std::mt19937_64 rng(32);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix3Xd src(3, 30);
  for (int k = 0; k < 30; ++k) src.col(k) = Eigen::Vector3d(3 * g(rng), 2 * g(rng), g(rng));
  // dst is a mirror image: the unconstrained orthogonal solution is the mirror (det -1).
  const Eigen::Matrix3d mirror = Eigen::Vector3d(1, 1, -1).asDiagonal();
  const Eigen::Matrix3Xd dst = (randomRotation(rng) * mirror) * src;
  const auto a = eval::umeyama(src, dst, eval::AlignMode::kSE3);
  CHECK(a.R.determinant() == Approx(1.0).margin(1e-12));
  CHECK((a.R.transpose() * a.R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-12);
  // No random proper rotation (nor small perturbations of R) does better.
  const double best = cost(src, dst, a.R);
  for (int i = 0; i < 2000; ++i) {
    CHECK(cost(src, dst, randomRotation(rng)) >= best - 1e-9);
    const Eigen::Matrix3d near = a.R * Eigen::AngleAxisd(0.01, Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized()).toRotationMatrix();
    CHECK(cost(src, dst, near) >= best - 1e-9);
  }
}

TEST_CASE("Umeyama flags collinear points as degenerate", "[eval]") {
  Eigen::Matrix3Xd src(3, 10);
  for (int k = 0; k < 10; ++k) src.col(k) = Eigen::Vector3d(k, 2.0 * k, 0.0);
  const auto a = eval::umeyama(src, src, eval::AlignMode::kSE3);
  CHECK(a.degenerate);
  // Still a least-squares minimizer: the points map onto themselves.
  for (int k = 0; k < 10; ++k) CHECK((a.apply(src.col(k)) - src.col(k)).norm() < 1e-9);
}

TEST_CASE("ATE statistics equal the hand-computed RMSE, mean, median and max", "[eval]") {
  auto gt = helix(5);
  auto est = gt;
  const double mags[5] = {1, 2, 3, 4, 10};
  for (int i = 0; i < 5; ++i) est[static_cast<std::size_t>(i)].p += mags[i] * Eigen::Vector3d(0.6, 0.0, 0.8);
  eval::AssociationOptions opt;
  opt.min_matches = 3;
  const auto r = eval::computeAte(est, gt, eval::AlignMode::kNone, opt);
  REQUIRE(r.association.pairs.size() == 5);
  // By hand: sqrt((1 + 4 + 9 + 16 + 100) / 5) = sqrt(26); mean 20/5 = 4; median 3; max 10.
  CHECK(r.translation_m.rmse == Approx(std::sqrt(26.0)).epsilon(1e-12));
  CHECK(r.translation_m.mean == Approx(4.0).epsilon(1e-12));
  CHECK(r.translation_m.median == Approx(3.0).epsilon(1e-12));
  CHECK(r.translation_m.max == Approx(10.0).epsilon(1e-12));
  CHECK(r.rotation_deg.max == 0.0);
  // Split along z (0.8 of each error) and across it (0.6): RMSE 0.8 and 0.6 sqrt(26), max 8 and 6,
  // and the squares add up to the total.
  CHECK(r.vertical_m.rmse == Approx(0.8 * std::sqrt(26.0)).epsilon(1e-12));
  CHECK(r.horizontal_m.rmse == Approx(0.6 * std::sqrt(26.0)).epsilon(1e-12));
  CHECK(r.vertical_m.max == Approx(8.0).epsilon(1e-12));
  CHECK(r.horizontal_m.max == Approx(6.0).epsilon(1e-12));
  CHECK(r.vertical_m.rmse * r.vertical_m.rmse + r.horizontal_m.rmse * r.horizontal_m.rmse ==
        Approx(r.translation_m.rmse * r.translation_m.rmse).epsilon(1e-12));
  // Even count: the median is the mean of the two middle values.
  CHECK(eval::computeStats({4, 1, 3, 2}).median == 2.5);
}

TEST_CASE("association matches within the time limit, one to one, and refuses too few pairs", "[eval]") {
  const auto gt = helix(100);  // 10 Hz
  std::mt19937_64 rng(33);
  std::uniform_real_distribution<double> jitter(-0.009, 0.009);
  auto est = gt;
  for (auto& p : est) p.t += jitter(rng);  // within the default 0.01 s
  const auto a = eval::associate(est, gt);
  CHECK(a.pairs.size() == 100);
  for (std::size_t k = 0; k < a.pairs.size(); ++k) CHECK(a.pairs[k].first == a.pairs[k].second);
  CHECK(a.max_abs_dt_s <= 0.009);

  // An estimate at 40 Hz over the 10 Hz ground truth: each ground-truth pose used once, by the
  // estimate closest in time (here the one at the same instant).
  std::vector<io::StampedPose> dense;
  for (int i = 0; i < 396; ++i) {
    io::StampedPose p = gt[static_cast<std::size_t>(i / 4)];
    p.t = 10.0 + 0.025 * i;
    dense.push_back(p);
  }
  const auto b = eval::associate(dense, gt);
  CHECK(b.pairs.size() == 99);
  for (const auto& [i, j] : b.pairs) CHECK(std::fabs(dense[i].t - gt[j].t) < 1e-9);

  // A 0.03 s clock offset: nothing matches within 0.01 s and the error gives the counts.
  auto shifted = gt;
  for (auto& p : shifted) p.t += 0.03;
  CHECK_THROWS_AS(eval::associate(shifted, gt), eval::EvaluationError);
  CHECK_THROWS_WITH(eval::associate(shifted, gt), Catch::Contains("only 0 of 100") && Catch::Contains("at least 10"));
  eval::AssociationOptions wide;
  wide.max_time_difference_s = 0.04;
  CHECK(eval::associate(shifted, gt, wide).pairs.size() == 100);
}

TEST_CASE("ATE after Sim(3) alignment is zero for a scaled, moved copy, and recovers the scale", "[eval]") {
  const auto gt = helix(200);
  std::mt19937_64 rng(34);
  const Eigen::Matrix3d R = randomRotation(rng);
  const Eigen::Vector3d t(100, -20, 5);
  const double s = 0.25;  // e.g. a monocular estimate at a quarter of the scale
  auto est = gt;
  for (auto& p : est) {
    p.p = s * (R * p.p) + t;
    p.q = Eigen::Quaterniond(R) * p.q;
  }
  const auto r = eval::computeAte(est, gt, eval::AlignMode::kSim3);
  // Coordinates up to ~100 m: double rounding ~1e-13 m; 1e-9 is the bound.
  CHECK(r.translation_m.max < 1e-9);
  CHECK(r.rotation_deg.max < 1e-6);
  CHECK(r.alignment.scale == Approx(1.0 / s).epsilon(1e-12));
  // SE(3) alignment cannot fix the scale: large error remains.
  CHECK(eval::computeAte(est, gt, eval::AlignMode::kSE3).translation_m.rmse > 1.0);
}

TEST_CASE("RPE reports a 1 % scale error as 1 %, a constant heading drift in deg/100m and a roll drift as tilt", "[eval]") {
  // Straight 500 m line at 1 m spacing; estimate 1 % too long: each 100 m segment is 101 m.
  std::vector<io::StampedPose> gt, est;
  for (int i = 0; i <= 500; ++i) {
    io::StampedPose p;
    p.t = 0.1 * i;
    p.p = Eigen::Vector3d(i, 0, 0);
    gt.push_back(p);
    p.p *= 1.01;
    est.push_back(p);
  }
  const auto ate = eval::computeAte(est, gt, eval::AlignMode::kNone);
  const auto rpe = eval::computeRpe(ate, 100.0);
  CHECK(rpe.segments == 401);  // starts 0..400 reach 100 m further
  CHECK(rpe.translation_percent.mean == Approx(1.0).epsilon(1e-9));
  CHECK(rpe.translation_percent.max == Approx(1.0).epsilon(1e-9));
  CHECK(rpe.rotation_deg_per_100m.max == 0.0);
  CHECK(rpe.vertical_percent.max < 1e-12);  // the line is level in both

  // Heading drifting 0.5 deg per metre of track: 50 deg over each 100 m segment = 50 deg/100m.
  auto drift = gt;
  for (std::size_t i = 0; i < drift.size(); ++i)
    drift[i].q = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * M_PI / 180.0 * static_cast<double>(i), Eigen::Vector3d::UnitZ()));
  const auto rpe_rot = eval::computeRpe(eval::computeAte(drift, gt, eval::AlignMode::kNone), 100.0);
  CHECK(rpe_rot.rotation_deg_per_100m.mean == Approx(50.0).epsilon(1e-9));
  CHECK(rpe_rot.tilt_deg_per_100m.max < 1e-9);  // a heading drift does not tilt

  // A roll drift of 0.01 deg per metre about W's x under the heading drift about the body's z:
  // q_i = Rx(0.01 i) Rz(0.5 i). A segment's error turns the up direction by the roll's 1 deg per
  // 100 m exactly (the body yaw about z leaves z), while the whole rotation error is ~50 deg.
  auto rolled = gt;
  for (std::size_t i = 0; i < rolled.size(); ++i) {
    const double k = static_cast<double>(i) * M_PI / 180.0;
    rolled[i].q = Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitX()) *
                                     Eigen::AngleAxisd(0.5 * k, Eigen::Vector3d::UnitZ()));
  }
  const auto rpe_roll = eval::computeRpe(eval::computeAte(rolled, gt, eval::AlignMode::kNone), 100.0);
  CHECK(rpe_roll.tilt_deg_per_100m.mean == Approx(1.0).epsilon(1e-9));
  CHECK(rpe_roll.tilt_deg_per_100m.max == Approx(1.0).epsilon(1e-9));
  CHECK(rpe_roll.rotation_deg_per_100m.mean > 49.0);

  // On a vehicle pitched by 30 deg a drift about W's up is still no tilt: the up direction is
  // taken in the ground truth's body frame, not the body's z.
  auto pitched = gt, pitched_drift = gt;
  const Eigen::Quaterniond pitch(Eigen::AngleAxisd(30.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  for (std::size_t i = 0; i < gt.size(); ++i) {
    pitched[i].q = pitch;
    pitched_drift[i].q = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * M_PI / 180.0 * static_cast<double>(i),
                                                              Eigen::Vector3d::UnitZ())) * pitch;
  }
  const auto rpe_pitched = eval::computeRpe(eval::computeAte(pitched_drift, pitched, eval::AlignMode::kNone), 100.0);
  CHECK(rpe_pitched.rotation_deg_per_100m.mean == Approx(50.0).epsilon(1e-9));
  CHECK(rpe_pitched.tilt_deg_per_100m.max < 1e-9);
  CHECK(rpe_pitched.vertical_percent.max < 1e-12);
  CHECK_THROWS_AS(eval::computeRpe(ate, 1000.0), eval::EvaluationError);  // longer than the track
}

TEST_CASE("RPE's vertical reports a climb error in percent and cancels a steady pitch error", "[eval]") {
  // Level 500 m line at 1 m spacing, level attitude.
  std::vector<io::StampedPose> gt;
  for (int i = 0; i <= 500; ++i) {
    io::StampedPose p;
    p.t = 0.1 * i;
    p.p = Eigen::Vector3d(i, 0, 0);
    gt.push_back(p);
  }
  // The estimate climbs 3 mm per metre with a level attitude (a vertical velocity error):
  // 0.3 m over each 100 m segment, 0.3 %. Its translation error is the same 0.3 %.
  auto climb = gt;
  for (std::size_t i = 0; i < climb.size(); ++i) climb[i].p.z() = 0.003 * static_cast<double>(i);
  const auto rpe_climb = eval::computeRpe(eval::computeAte(climb, gt, eval::AlignMode::kNone), 100.0);
  CHECK(rpe_climb.vertical_percent.mean == Approx(0.3).epsilon(1e-9));
  CHECK(rpe_climb.vertical_percent.max == Approx(0.3).epsilon(1e-9));
  CHECK(rpe_climb.translation_percent.max == Approx(0.3).epsilon(1e-9));
  CHECK(rpe_climb.tilt_deg_per_100m.max == 0.0);

  // The same climb from a steady 0.2 deg pitch error (the trajectory and every attitude turned
  // about W's y at the start, what a pitch/accelerometer-bias pair does): the ATE's vertical
  // grows with distance, 500 m * sin(0.2 deg) = 1.745 m at the end, but each segment's relative
  // pose is the truth's, so RPE's vertical is 0.
  const Eigen::Quaterniond dq(Eigen::AngleAxisd(-0.2 * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  auto pitched = gt;
  for (auto& p : pitched) {
    p.p = dq * p.p;
    p.q = dq * p.q;
  }
  const auto ate_pitched = eval::computeAte(pitched, gt, eval::AlignMode::kNone);
  CHECK(ate_pitched.vertical_m.max == Approx(500.0 * std::sin(0.2 * M_PI / 180.0)).epsilon(1e-9));
  const auto rpe_pitched = eval::computeRpe(ate_pitched, 100.0);
  CHECK(rpe_pitched.vertical_percent.max < 1e-9);
  CHECK(rpe_pitched.translation_percent.max < 1e-9);

  // A climb along a vehicle pitched 30 deg up on a 30 deg ramp is measured in W's up, not the
  // body's z: the estimate's track is 2 % longer along the ramp, 1 % of the segment vertically
  // (2 % * sin 30 deg), and the rest is along. The segment is 99.5 m so that the rounding of the
  // ramp's 1 m steps cannot move a segment's end to the next pose: each spans 100 steps, 100 m.
  const Eigen::Quaterniond up30(Eigen::AngleAxisd(-30.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  auto ramp = gt, ramp_long = gt;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    ramp[i].p = up30 * gt[i].p;
    ramp[i].q = up30;
    ramp_long[i].p = 1.02 * ramp[i].p;
    ramp_long[i].q = up30;
  }
  const auto rpe_ramp = eval::computeRpe(eval::computeAte(ramp_long, ramp, eval::AlignMode::kNone), 99.5);
  CHECK(rpe_ramp.segments == 401);
  CHECK(rpe_ramp.translation_percent.max == Approx(2.0 * 100.0 / 99.5).epsilon(1e-9));
  CHECK(rpe_ramp.vertical_percent.mean == Approx(1.0 * 100.0 / 99.5).epsilon(1e-9));
  CHECK(rpe_ramp.vertical_percent.max == Approx(1.0 * 100.0 / 99.5).epsilon(1e-9));
}

TEST_CASE("error plots are written as PNG files by gnuplot", "[eval]") {
  const auto gt = helix(300);
  auto est = gt;
  std::mt19937_64 rng(35);
  std::normal_distribution<double> g(0.0, 0.3);
  for (auto& p : est) p.p += Eigen::Vector3d(g(rng), g(rng), g(rng));
  const auto ate = eval::computeAte(est, gt, eval::AlignMode::kSE3);
  test::ScratchDir dir("plots");
  const auto files = eval::writeErrorPlots(dir.str() + "/out", ate, "helix_test");
  for (const auto& png : {files.trajectory_png, files.error_png}) {
    std::ifstream in(png, std::ios::binary);
    char magic[8] = {};
    in.read(magic, 8);
    CHECK(std::string(magic + 1, 3) == "PNG");  // \x89 P N G
    CHECK(std::filesystem::file_size(png) > 10000);  // a 1200x900 plot, not an empty image
  }
}

TEST_CASE("without gnuplot on PATH the plot call fails with an actionable message", "[eval]") {
  const auto gt = helix(50);
  const auto ate = eval::computeAte(gt, gt, eval::AlignMode::kSE3);
  test::ScratchDir dir("noplot");
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ::setenv("PATH", dir.str().c_str(), 1);  // an empty folder: no gnuplot there
  CHECK_THROWS_WITH(eval::writeErrorPlots(dir.str() + "/out", ate, "x"),
                    Catch::Contains("gnuplot was not found") && Catch::Contains("gnuplot-nox"));
  ::setenv("PATH", saved.c_str(), 1);
}
