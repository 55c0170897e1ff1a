// Tests of the IMU/odometer preintegration (factors/preintegrated_imu_odom.h) and its factor
// (factors/imu_odom_factor.h), paper eq. 5-9. Synthetic data only: a smooth non-holonomic rail
// trajectory with analytic shape, whose IMU and odometer readings are derived from the motion.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "autodiff_imu_odom.h"

#include <Eigen/Eigenvalues>
#include "raillomer/factors/imu_odom_factor.h"
#include "raillomer/factors/preintegrated_imu_odom.h"
#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/factor_graph.h"
#include "raillomer/graph/jacobian_checker.h"
#include "raillomer/graph/key.h"
#include "raillomer/graph/so3.h"
#include "raillomer/graph/values.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

// Allocation counter for the "no heap on hot paths" test: this executable's malloc forwards to
// glibc's and counts calls while enabled (operator new and Eigen's aligned_malloc both end here).
namespace {
bool g_count_allocations = false;
long g_allocations = 0;
}  // namespace
extern "C" void* __libc_malloc(std::size_t size) noexcept;
extern "C" void* malloc(std::size_t size) noexcept {
  if (g_count_allocations) ++g_allocations;
  return __libc_malloc(size);
}

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using raillomer::Factor;
using raillomer::FactorPtr;
using raillomer::Key;
using raillomer::NoiseModel;
using raillomer::Values;
using raillomer::factors::ImuOdomFactor;
using raillomer::factors::ImuOdomParams;
using raillomer::factors::PreintegratedImuOdom;
using raillomer::keys::B;
using raillomer::keys::C;
using raillomer::keys::V;
using raillomer::keys::X;
using Vector6d = PreintegratedImuOdom::Vector6d;
namespace so3 = raillomer::so3;

// ------------------------------------------------------------------------------------------
// Synthetic rig and trajectory.

struct Rig {
  Matrix3d R_b_o;
  Vector3d p_b_o;
};

// Odometer mounted yawed by ~90 deg with a small tilt, 1.2 m forward-ish of the IMU: both the
// mounting rotation and the lever arm are far from trivial.
Rig testRig() {
  return Rig{so3::exp<double>(Vector3d(0.02, -0.03, 1.6)), Vector3d(1.2, -0.5, -0.9)};
}

struct State {
  Vector3d p_w_b;
  Matrix3d R_w_b;
  Vector3d v_w;
};

struct Readings {
  Vector3d acc_b, gyro_b;
  double speed_o;
};

// Point O follows a smooth curve at ~8 m/s; frame O has its x axis along O's velocity (or against
// it when moving backward, direction = -1) and rolls sinusoidally about it, so O's velocity in O
// is exactly [s, 0, 0] (non-holonomic). B follows from the mounting: R_w_b = R_w_o R_b_o^T,
// p_w_b = p_O - R_w_b p_b_o. Velocities and accelerations of B come from 4th-order central
// differences of this analytic motion (truncation ~h^4 f^(5) < 1e-11, round-off < 1e-8 m/s^2 at
// the steps below), far below the integration error the tests measure.
class Trajectory {
 public:
  Trajectory(const Rig& rig, double direction, const Vector6d& bias, double scale, bool standstill = false)
      : rig_(rig), direction_(direction), bias_(bias), scale_(scale), standstill_(standstill) {}

  void pose(double t, Vector3d* p_w_b, Matrix3d* R_w_b) const {
    Vector3d p_o, v_o;
    Matrix3d R_w_o;
    if (standstill_) {
      p_o = Vector3d(3.0, -2.0, 0.5);
      R_w_o = so3::exp<double>(Vector3d(0.05, -0.08, 0.7));
    } else {
      p_o = Vector3d(8.0 * t + 2.0 * std::sin(0.5 * t), 3.0 * std::sin(0.7 * t), 0.5 * std::sin(0.9 * t));
      v_o = Vector3d(8.0 + std::cos(0.5 * t), 2.1 * std::cos(0.7 * t), 0.45 * std::cos(0.9 * t));
      const Vector3d x = direction_ * v_o.normalized();
      const double yaw = std::atan2(x.y(), x.x());
      const double pitch = std::atan2(-x.z(), std::hypot(x.x(), x.y()));
      const double roll = 0.1 * std::sin(1.3 * t);
      R_w_o = (Eigen::AngleAxisd(yaw, Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Vector3d::UnitY()) *
               Eigen::AngleAxisd(roll, Vector3d::UnitX()))
                  .toRotationMatrix();
    }
    *R_w_b = R_w_o * rig_.R_b_o.transpose();
    *p_w_b = p_o - *R_w_b * rig_.p_b_o;
  }

  State state(double t) const {
    State s;
    pose(t, &s.p_w_b, &s.R_w_b);
    s.v_w = d1p(t);
    return s;
  }

  // Exact readings: specific force and rate with the biases, odometer speed of O divided by c.
  Readings readings(double t) const {
    const State s = state(t);
    const Vector3d a_w = d2p(t);
    const Vector3d g_w(0.0, 0.0, kGravity);
    const Vector3d omega_b = omega(t);
    Readings r;
    r.acc_b = s.R_w_b.transpose() * (a_w + g_w) + bias_.head<3>();
    r.gyro_b = omega_b + bias_.tail<3>();
    const Vector3d v_O_w = s.v_w + s.R_w_b * omega_b.cross(rig_.p_b_o);
    const Matrix3d R_w_o = s.R_w_b * rig_.R_b_o;
    r.speed_o = (R_w_o.transpose() * v_O_w).x() / scale_;
    return r;
  }

  // Lateral and vertical velocity of O in O (zero by construction; returned to verify it).
  Vector3d velocityOfOInO(double t) const {
    const State s = state(t);
    const Vector3d v_O_w = s.v_w + s.R_w_b * omega(t).cross(rig_.p_b_o);
    return (s.R_w_b * rig_.R_b_o).transpose() * v_O_w;
  }

  Vector3d omega(double t) const {
    const double h = 1e-3;
    Matrix3d R[4];
    Vector3d p;
    pose(t - 2 * h, &p, &R[0]);
    pose(t - h, &p, &R[1]);
    pose(t + h, &p, &R[2]);
    pose(t + 2 * h, &p, &R[3]);
    Matrix3d R0;
    pose(t, &p, &R0);
    const Matrix3d Rdot = (R[0] - 8.0 * R[1] + 8.0 * R[2] - R[3]) / (12.0 * h);
    const Matrix3d W = R0.transpose() * Rdot;
    return 0.5 * Vector3d(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1));
  }

  Vector3d d1p(double t) const {
    const double h = 1e-3;
    return (P(t - 2 * h) - 8.0 * P(t - h) + 8.0 * P(t + h) - P(t + 2 * h)) / (12.0 * h);
  }
  Vector3d d2p(double t) const {
    const double h = 2e-3;
    return (-P(t - 2 * h) + 16.0 * P(t - h) - 30.0 * P(t) + 16.0 * P(t + h) - P(t + 2 * h)) / (12.0 * h * h);
  }

  const Vector6d& bias() const { return bias_; }
  double scale() const { return scale_; }
  static constexpr double kGravity = 9.81;

 private:
  Vector3d P(double t) const {
    Vector3d p;
    Matrix3d R;
    pose(t, &p, &R);
    return p;
  }
  Rig rig_;
  double direction_;
  Vector6d bias_;
  double scale_;
  bool standstill_;
};

ImuOdomParams paramsFor(const Rig& rig, bool odometer = true) {
  ImuOdomParams p;
  p.gravity_mps2 = Trajectory::kGravity;
  p.R_b_o = rig.R_b_o;
  p.p_b_o = rig.p_b_o;
  p.use_odometer = odometer;
  return p;
}

Vector6d trueBias() {
  Vector6d b;
  b << 0.05, -0.03, 0.08, 0.004, -0.002, 0.003;
  return b;
}

// Exact readings from t0 to t0 + n/rate_hz, integrated with the given linearization point.
std::shared_ptr<PreintegratedImuOdom> preintegrate(const Trajectory& tr, const ImuOdomParams& params, double t0,
                                                   int n, double rate_hz, const Vector6d& bias_lin, double scale_lin) {
  const double dt = 1.0 / rate_hz;
  const Readings r0 = tr.readings(t0);
  auto m = std::make_shared<PreintegratedImuOdom>(params, bias_lin, scale_lin, r0.acc_b, r0.gyro_b, r0.speed_o);
  for (int k = 1; k <= n; ++k) {
    const Readings r = tr.readings(t0 + k * dt);
    REQUIRE(m->integrate(dt, r.acc_b, r.gyro_b, r.speed_o));
  }
  return m;
}

Eigen::VectorXd poseAmbient(const State& s) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = s.R_w_b;
  T.translation() = s.p_w_b;
  return raillomer::poseToAmbient(T);
}

// Ambient blocks of the factor at states i, j with biases and scales.
std::vector<Eigen::VectorXd> blocksAt(const State& si, const Vector6d& bi, double ci, const State& sj,
                                      const Vector6d& bj, double cj, bool odometer) {
  std::vector<Eigen::VectorXd> b;
  b.push_back(poseAmbient(si));
  b.push_back(si.v_w);
  b.push_back(bi);
  if (odometer) b.push_back(Eigen::VectorXd::Constant(1, ci));
  b.push_back(poseAmbient(sj));
  b.push_back(sj.v_w);
  b.push_back(bj);
  if (odometer) b.push_back(Eigen::VectorXd::Constant(1, cj));
  return b;
}

Eigen::VectorXd residualAt(const Factor& f, const std::vector<Eigen::VectorXd>& blocks) {
  std::vector<const double*> ptrs;
  for (const auto& b : blocks) ptrs.push_back(b.data());
  Eigen::VectorXd r(f.residualDim());
  REQUIRE(f.evaluate(ptrs.data(), r.data(), nullptr));
  return r;
}

void insertState(Values& values, std::uint64_t i, const State& s, const Vector6d& b, double c) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = s.R_w_b;
  T.translation() = s.p_w_b;
  values.insertPose(X(i), T);
  values.insertVector(V(i), s.v_w);
  values.insertVector(B(i), b);
  values.insertVector(C(i), Eigen::VectorXd::Constant(1, c));
}

// Test-local priors for the small solve (the project's prior factors are another module's job).
class PosePrior final : public Factor {
 public:
  PosePrior(Key k, const Eigen::Isometry3d& T, double sigma)
      : Factor({k}, {raillomer::manifolds::pose()}, 6, NoiseModel::isotropic(6, sigma)), T_(T) {}
  std::string name() const override { return "test_pose_prior"; }
  bool evaluate(const double* const* x, double* residual, double** jacobians) const override {
    const Eigen::Map<const Vector3d> p(x[0]);
    const Eigen::Map<const Eigen::Quaterniond> q(x[0] + 3);
    Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residual);
    r.head<3>() = p - T_.translation();
    r.tail<3>() = so3::log<double>(Matrix3d(T_.rotation().transpose() * q.toRotationMatrix()));
    if (jacobians && jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> J(jacobians[0]);
      J.setIdentity();
      J.bottomRightCorner<3, 3>() = so3::rightJacobianInverse(r.tail<3>());
    }
    return true;
  }

 private:
  Eigen::Isometry3d T_;
};

class VectorPrior final : public Factor {
 public:
  VectorPrior(Key k, const Eigen::VectorXd& x0, double sigma)
      : Factor({k}, {raillomer::manifolds::vector(static_cast<int>(x0.size()))}, static_cast<int>(x0.size()),
               NoiseModel::isotropic(static_cast<int>(x0.size()), sigma)),
        x0_(x0) {}
  std::string name() const override { return "test_vector_prior"; }
  bool evaluate(const double* const* x, double* residual, double** jacobians) const override {
    const int n = static_cast<int>(x0_.size());
    Eigen::Map<Eigen::VectorXd>(residual, n) = Eigen::Map<const Eigen::VectorXd>(x[0], n) - x0_;
    if (jacobians && jacobians[0]) Eigen::Map<Eigen::MatrixXd>(jacobians[0], n, n).setIdentity();
    return true;
  }

 private:
  Eigen::VectorXd x0_;
};

// Central-difference checker tolerances: the defaults (abs 1e-6, rel 1e-5, h = 1e-6). The largest
// residual entries are ~20 m, so round-off is ~eps * 20 / h = 4e-9 and truncation ~h^2 = 1e-12:
// both orders of magnitude below the tolerance, while a wrong Jacobian block is off by O(1).
raillomer::JacobianCheckOptions checkerOptions() { return raillomer::JacobianCheckOptions{}; }

// Dense QR, 50 iterations, the given function and parameter tolerances: the small solves below
// run to convergence, so what they recover is the estimator's optimum, not an early stop.
raillomer::SolverOptions smallSolveOptions(double tolerance) {
  raillomer::SolverOptions opt;
  opt.max_iterations = 50;
  opt.max_time_s = 10.0;
  opt.function_tolerance = tolerance;
  opt.parameter_tolerance = tolerance;
  opt.linear_solver = raillomer::LinearSolver::DenseQR;
  return opt;
}

}  // namespace

// ------------------------------------------------------------------------------------------

TEST_CASE("synthetic trajectory is non-holonomic at O and readings are consistent", "[factors][preintegration]") {
  // Guards the test data itself: O's lateral and vertical velocity vanish (to the numerical
  // differentiation error, < 1e-8 m/s), and a stationary IMU reads +g on its up axis.
  const Rig rig = testRig();
  for (double dir : {1.0, -1.0}) {
    const Trajectory tr(rig, dir, trueBias(), 1.03);
    for (double t : {0.0, 0.37, 1.2}) {
      const Vector3d v = tr.velocityOfOInO(t);
      CHECK(std::abs(v.y()) < 1e-8);
      CHECK(std::abs(v.z()) < 1e-8);
      CHECK(dir * v.x() > 5.0);  // moving along +x_o forward, along -x_o backward
      CHECK(dir * tr.readings(t).speed_o > 0.0);
    }
  }
  const Trajectory still(rig, 1.0, Vector6d::Zero(), 1.0, true);
  const State s = still.state(0.3);
  const Vector3d up_in_b = s.R_w_b.transpose() * Vector3d::UnitZ();
  CHECK(still.readings(0.3).acc_b.dot(up_in_b) == Approx(Trajectory::kGravity).margin(1e-6));
  CHECK(still.readings(0.3).speed_o == Approx(0.0).margin(1e-9));
}

TEST_CASE("preintegration residual at the true states is zero up to second-order discretisation error",
          "[factors][preintegration]") {
  // Midpoint/trapezoid integration is second order: the residual at the true states comes only
  // from discretisation, so it must be small at 400 Hz and shrink ~4x from 400 to 800 Hz. A model
  // error (wrong lever arm, wrong gravity sign, wrong R_b_o) would not shrink with the rate.
  const Rig rig = testRig();
  const double c = 1.03;
  for (double dir : {1.0, -1.0}) {
    INFO("direction " << dir);
    const Trajectory tr(rig, dir, trueBias(), c);
    const double t0 = 0.2, T = 1.0;
    const State si = tr.state(t0), sj = tr.state(t0 + T);
    Eigen::VectorXd r400, r800;
    for (double rate : {400.0, 800.0}) {
      auto m = preintegrate(tr, paramsFor(rig), t0, static_cast<int>(rate * T), rate, trueBias(), c);
      REQUIRE(m->deltaT() == Approx(T).epsilon(1e-12));
      ImuOdomFactor f(0, 1, m);
      const Eigen::VectorXd r = residualAt(f, blocksAt(si, trueBias(), c, sj, trueBias(), c, true));
      (rate == 400.0 ? r400 : r800) = r;
    }
    INFO("r400 = " << r400.transpose());
    INFO("r800 = " << r800.transpose());
    // Bounds at 400 Hz over 1 s: the trapezoid's global error is ~T dt^2 / 12 times the second
    // derivative of the integrands (~1 m/s^4, ~0.1 rad/s^3 on this trajectory), i.e. ~5e-7 and
    // ~5e-8; the bounds keep a 20x margin and are 10x tighter than the brief's 1e-4 in alpha.
    // The ratio test below is the sharp one.
    CHECK(r400.segment<3>(0).norm() < 1e-5);   // alpha, m
    CHECK(r400.segment<3>(3).norm() < 1e-5);   // beta, m/s
    CHECK(r400.segment<3>(6).norm() < 1e-6);   // theta, rad
    CHECK(r400.segment<3>(15).norm() < 1e-5);  // phi, m
    CHECK(r400.segment<6>(9).norm() == 0.0);   // equal biases
    CHECK(r400(18) == 0.0);                    // equal scales
    // Second order: halving dt divides each error by ~4 (3..5 allows the next-order term).
    for (int blk : {0, 3, 6, 15}) {
      const double e400 = r400.segment<3>(blk).norm(), e800 = r800.segment<3>(blk).norm();
      INFO("block " << blk << " e400 " << e400 << " e800 " << e800);
      CHECK(e400 / e800 > 3.0);
      CHECK(e400 / e800 < 5.0);
    }
  }
}

TEST_CASE("preintegration factor Jacobians match central differences at 100+ random points",
          "[factors][preintegration]") {
  const Rig rig = testRig();
  const double c = 0.97;
  struct Case {
    const char* label;
    double direction;
    bool standstill;
    double t0, T, rate_hz;
    double pose_sigma;  // tangent sigma of the random points for the pose blocks (m and rad)
  };
  // Forward/backward/standstill (zero speed), long (1 s) and short (2.5 ms = one 400 Hz step)
  // intervals, small (0.05 rad) and large (0.8 rad) rotation perturbations.
  const Case cases[] = {
      {"forward 1 s small", 1.0, false, 0.1, 1.0, 400.0, 0.05},
      {"backward 1 s small", -1.0, false, 0.3, 1.0, 400.0, 0.05},
      {"standstill 1 s", 1.0, true, 0.0, 1.0, 400.0, 0.05},
      {"forward 2.5 ms", 1.0, false, 0.5, 0.0025, 400.0, 0.05},
      {"backward 2.5 ms large rotation", -1.0, false, 0.5, 0.0025, 400.0, 0.8},
      {"forward 1 s large rotation", 1.0, false, 0.7, 1.0, 400.0, 0.8},
  };
  int points = 0;
  std::uint64_t seed = 100;
  for (bool odometer : {true, false}) {
    for (const Case& k : cases) {
      INFO(k.label << (odometer ? " IMU+ODO" : " IMU-only"));
      const Trajectory tr(rig, k.direction, trueBias(), c, k.standstill);
      // Linearized at zero bias: the base point's bias differs from b_lin, so the correction
      // terms (J_gamma_bg db_g through Jr) are exercised.
      auto m = preintegrate(tr, paramsFor(rig, odometer), k.t0, static_cast<int>(std::lround(k.T * k.rate_hz)),
                            k.rate_hz, Vector6d::Zero(), c);
      ImuOdomFactor f(0, 1, m);
      const auto base =
          blocksAt(tr.state(k.t0), trueBias(), c, tr.state(k.t0 + k.T), trueBias(), c, odometer);
      std::vector<double> sigmas;
      for (int b = 0; b < f.numBlocks(); ++b) {
        const int dim = f.tangentDim(b);
        sigmas.push_back(dim == 6 && f.manifold(b).name() == "pose" ? k.pose_sigma : dim == 3 ? 0.5 : 0.05);
      }
      const int count = 9;
      const auto report = raillomer::checkJacobiansAtRandomPoints(f, base, sigmas, count, seed++, checkerOptions());
      points += report.points;
      INFO(report.summary());
      REQUIRE(report.evaluated);
      REQUIRE(report.ok);
    }
  }
  CHECK(points >= 100);
}

TEST_CASE("IMU-only twin equals the first 15 rows of the IMU+ODO factor", "[factors][preintegration]") {
  // "w/o ODO" must remove exactly the odometer rows and the c blocks: same residual, Jacobians
  // and covariance on the shared rows (bit-for-bit up to 1e-12 relative: same arithmetic).
  const Rig rig = testRig();
  const Trajectory tr(rig, 1.0, trueBias(), 1.02);
  auto m_odo = preintegrate(tr, paramsFor(rig, true), 0.2, 200, 400.0, Vector6d::Zero(), 1.02);
  auto m_imu = preintegrate(tr, paramsFor(rig, false), 0.2, 200, 400.0, Vector6d::Zero(), 1.02);
  ImuOdomFactor f_odo(3, 4, m_odo), f_imu(3, 4, m_imu);
  REQUIRE(f_odo.residualDim() == 19);
  REQUIRE(f_imu.residualDim() == 15);
  REQUIRE(f_odo.numBlocks() == 8);
  REQUIRE(f_imu.numBlocks() == 6);
  const std::vector<Key> expect_odo = {X(3), V(3), B(3), C(3), X(4), V(4), B(4), C(4)};
  const std::vector<Key> expect_imu = {X(3), V(3), B(3), X(4), V(4), B(4)};
  CHECK(f_odo.keys() == expect_odo);
  CHECK(f_imu.keys() == expect_imu);
  CHECK(f_odo.name() == "imu_odom_preintegration");
  CHECK(f_imu.name() == "imu_preintegration");

  State si = tr.state(0.2), sj = tr.state(0.7);
  sj.p_w_b += Vector3d(0.1, -0.2, 0.05);  // off the truth so every row is non-trivial
  sj.R_w_b = sj.R_w_b * so3::exp<double>(Vector3d(0.02, 0.01, -0.03));
  const auto bo = blocksAt(si, trueBias(), 1.0, sj, 0.5 * trueBias(), 1.05, true);
  const auto bi = blocksAt(si, trueBias(), 1.0, sj, 0.5 * trueBias(), 1.05, false);
  std::vector<const double*> po, pi;
  for (const auto& b : bo) po.push_back(b.data());
  for (const auto& b : bi) pi.push_back(b.data());
  Eigen::VectorXd ro(19), ri(15);
  const int map_o[6] = {0, 1, 2, 4, 5, 6};  // IMU-only block -> IMU+ODO block
  std::vector<Eigen::MatrixXd> Jo(8), Ji(6);
  std::vector<double*> jo(8), ji(6);
  std::vector<std::vector<double>> store_o(8), store_i(6);
  for (int b = 0; b < 8; ++b) {
    store_o[b].resize(19 * f_odo.tangentDim(b));
    jo[b] = store_o[b].data();
  }
  for (int b = 0; b < 6; ++b) {
    store_i[b].resize(15 * f_imu.tangentDim(b));
    ji[b] = store_i[b].data();
  }
  REQUIRE(f_odo.evaluate(po.data(), ro.data(), jo.data()));
  REQUIRE(f_imu.evaluate(pi.data(), ri.data(), ji.data()));
  CHECK((ro.head<15>() - ri).norm() <= 1e-12 * (1.0 + ri.norm()));
  CHECK(ro.tail<4>().norm() > 1e-3);  // the odometer rows carry information
  for (int b = 0; b < 6; ++b) {
    const int n = f_imu.tangentDim(b);
    using RM = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const RM A = Eigen::Map<RM>(store_o[map_o[b]].data(), 19, n).topRows(15);
    const RM Bm = Eigen::Map<RM>(store_i[b].data(), 15, n);
    INFO("block " << b);
    CHECK((A - Bm).norm() <= 1e-12 * (1.0 + Bm.norm()));
  }
  const Eigen::MatrixXd So = m_odo->residualCovariance(), Si = m_imu->residualCovariance();
  CHECK((So.topLeftCorner(15, 15) - Si).norm() <= 1e-12 * Si.norm());
}

TEST_CASE("AutoDiff reference residual equals the analytic factor", "[factors][preintegration]") {
  // The benchmark compares the analytic factor with ceres::AutoDiffCostFunction over the same
  // templated residual; both must compute the same thing: whitened residual to 1e-9, and the
  // AutoDiff ambient Jacobian times PlusJacobian equal to the analytic whitened tangent Jacobian
  // (1e-7 relative: whitening multiplies entries by up to ~1e6, products of exact terms).
  const Rig rig = testRig();
  for (bool odometer : {true, false}) {
    INFO((odometer ? "IMU+ODO" : "IMU-only"));
    const Trajectory tr(rig, -1.0, trueBias(), 1.01);
    auto m = preintegrate(tr, paramsFor(rig, odometer), 0.4, 400, 400.0, Vector6d::Zero(), 1.01);
    auto f = std::make_shared<ImuOdomFactor>(0, 1, m);
    State si = tr.state(0.4), sj = tr.state(1.4);
    sj.p_w_b += Vector3d(0.3, 0.1, -0.2);
    sj.R_w_b = sj.R_w_b * so3::exp<double>(Vector3d(0.1, -0.05, 0.2));
    const auto blocks = blocksAt(si, 0.8 * trueBias(), 0.99, sj, trueBias(), 1.01, odometer);
    std::vector<const double*> ptrs;
    for (const auto& b : blocks) ptrs.push_back(b.data());
    const int nr = f->residualDim(), nb = f->numBlocks();

    std::unique_ptr<ceres::CostFunction> ad(odometer ? raillomer::bench::makeImuOdomAutoDiff(f)
                                                     : raillomer::bench::makeImuOnlyAutoDiff(f));
    Eigen::VectorXd r_ad(nr), r_an(nr);
    std::vector<std::vector<double>> J_ad(nb), J_an(nb);
    std::vector<double*> jad(nb), jan(nb);
    for (int b = 0; b < nb; ++b) {
      J_ad[b].resize(nr * f->ambientDim(b));
      J_an[b].resize(nr * f->tangentDim(b));
      jad[b] = J_ad[b].data();
      jan[b] = J_an[b].data();
    }
    REQUIRE(ad->Evaluate(ptrs.data(), r_ad.data(), jad.data()));
    REQUIRE(f->evaluateWhitened(ptrs.data(), r_an.data(), jan.data()));
    INFO("r_an = " << r_an.transpose());
    CHECK((r_ad - r_an).cwiseAbs().maxCoeff() < 1e-9 * (1.0 + r_an.cwiseAbs().maxCoeff()));
    using RM = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    for (int b = 0; b < nb; ++b) {
      const int na = f->ambientDim(b), nt = f->tangentDim(b);
      RM plus(na, nt);
      REQUIRE(f->manifold(b).PlusJacobian(ptrs[b], plus.data()));
      const RM Jt_ad = Eigen::Map<RM>(J_ad[b].data(), nr, na) * plus;
      const RM Jt_an = Eigen::Map<RM>(J_an[b].data(), nr, nt);
      INFO("block " << b);
      CHECK((Jt_ad - Jt_an).cwiseAbs().maxCoeff() < 1e-7 * (1.0 + Jt_an.cwiseAbs().maxCoeff()));
    }
  }
}

TEST_CASE("first-order bias correction matches re-integration to second order", "[factors][preintegration]") {
  // For a bias change eps * d, corrected deltas differ from re-integrated ones by O(eps^2):
  // halving eps divides the error by ~4 (3.5..4.5 allows the O(eps^3) term), while the
  // first-order effect itself (re-integrated minus uncorrected) only halves.
  const Rig rig = testRig();
  const Trajectory tr(rig, 1.0, trueBias(), 1.0);
  const Vector6d b0 = trueBias();
  auto m0 = preintegrate(tr, paramsFor(rig), 0.0, 400, 400.0, b0, 1.0);
  Vector6d d;
  d << 0.8, -0.5, 0.3, 0.06, 0.04, -0.08;  // m/s^2 and rad/s per unit eps
  auto errorFor = [&](double eps, double* first_order) {
    const Vector6d b = b0 + eps * d;
    PreintegratedImuOdom re(*m0);
    re.repropagate(b, 1.0);
    const PreintegratedImuOdom::Corrected cor = m0->corrected(b);
    Eigen::Matrix<double, 12, 1> e, f1;
    e << cor.alpha - re.alpha(), cor.beta - re.beta(), so3::logQuat<double>(re.gamma().conjugate() * cor.gamma),
        cor.phi_unscaled - re.phiUnscaled();
    f1 << re.alpha() - m0->alpha(), re.beta() - m0->beta(), so3::logQuat<double>(m0->gamma().conjugate() * re.gamma()),
        re.phiUnscaled() - m0->phiUnscaled();
    *first_order = f1.norm();
    return e.norm();
  };
  double f_a, f_b, f_c;
  const double e_a = errorFor(0.1, &f_a), e_b = errorFor(0.05, &f_b), e_c = errorFor(0.025, &f_c);
  INFO("errors " << e_a << " " << e_b << " " << e_c << " first-order " << f_a << " " << f_b << " " << f_c);
  CHECK(e_a / e_b > 3.5);
  CHECK(e_a / e_b < 4.5);
  CHECK(e_b / e_c > 3.5);
  CHECK(e_b / e_c < 4.5);
  CHECK(f_a / f_b == Approx(2.0).epsilon(0.1));
  CHECK(e_a < 0.05 * f_a);  // the correction removes > 95 % of the bias effect at eps = 0.1
}

TEST_CASE("Monte-Carlo covariance of the residual matches the propagated covariance",
          "[factors][preintegration]") {
  // N = 2000 noisy runs (fixed seed) over 1 s at 400 Hz with white noise on every reading and
  // random walks on b_a, b_g and c; the residual at the true states is the delta error. For a
  // Gaussian, a sample variance has relative std sqrt(2/N) = 3.2 %, so the 10 % bound per
  // diagonal entry is 3.1 sigma. The propagated model differs from the simulated discrete noise
  // by O(1/N_steps) = 0.25 % (endpoint half-weights of the trapezoid), negligible here.
  const Rig rig = testRig();
  const double c0 = 1.02;
  const Vector6d b0 = trueBias();
  const Trajectory tr(rig, 1.0, b0, c0);
  ImuOdomParams p = paramsFor(rig);
  // Densities large enough that each noise source matters, small enough to stay linear.
  p.accel_noise_density = 0.02;
  p.gyro_noise_density = 0.002;
  p.accel_bias_random_walk = 0.01;
  p.gyro_bias_random_walk = 0.001;
  p.odom_speed_noise_density = 0.05;
  p.odom_lateral_noise_density = 0.02;
  p.odom_vertical_noise_density = 0.03;
  p.odom_scale_random_walk = 0.002;
  const double rate = 400.0, dt = 1.0 / rate, t0 = 0.3;
  const int n = 400;

  // Noise-free readings without biases (the runs add their own bias and scale paths).
  const Trajectory clean(rig, 1.0, Vector6d::Zero(), 1.0);
  std::vector<Readings> truth(n + 1);
  for (int k = 0; k <= n; ++k) truth[k] = clean.readings(t0 + k * dt);
  const State si = tr.state(t0), sj = tr.state(t0 + n * dt);

  const int runs = 2000;
  std::mt19937_64 rng(20261213);
  std::normal_distribution<double> N01(0.0, 1.0);
  auto randn3 = [&]() { return Vector3d(N01(rng), N01(rng), N01(rng)); };
  const double sa = p.accel_noise_density / std::sqrt(dt), sg = p.gyro_noise_density / std::sqrt(dt);
  const Vector3d so =
      Vector3d(p.odom_speed_noise_density, p.odom_lateral_noise_density, p.odom_vertical_noise_density) /
      std::sqrt(dt);
  const double rwa = p.accel_bias_random_walk * std::sqrt(dt), rwg = p.gyro_bias_random_walk * std::sqrt(dt),
               rwc = p.odom_scale_random_walk * std::sqrt(dt);

  Eigen::Matrix<double, 19, 19> sum_rr = Eigen::Matrix<double, 19, 19>::Zero();
  Eigen::Matrix<double, 19, 1> sum_r = Eigen::Matrix<double, 19, 1>::Zero();
  Eigen::MatrixXd Sigma;
  for (int run = 0; run < runs; ++run) {
    Vector6d b = b0;
    double c = c0;
    auto reading = [&](int k, Vector3d* acc, Vector3d* gyro, Vector3d* v_o) {
      *acc = truth[k].acc_b + b.head<3>() + sa * randn3();
      *gyro = truth[k].gyro_b + b.tail<3>() + sg * randn3();
      // c v_hat = v_o + eta: the true O velocity is [s, 0, 0] (non-holonomic).
      *v_o = (Vector3d(truth[k].speed_o, 0.0, 0.0) + so.cwiseProduct(randn3())) / c;
    };
    Vector3d acc, gyro, v_o;
    reading(0, &acc, &gyro, &v_o);
    PreintegratedImuOdom m(p, b0, c0, acc, gyro, v_o);
    for (int k = 1; k <= n; ++k) {
      b.head<3>() += rwa * randn3();
      b.tail<3>() += rwg * randn3();
      c += rwc * N01(rng);
      reading(k, &acc, &gyro, &v_o);
      m.integrate(dt, acc, gyro, v_o);
    }
    auto mp = std::make_shared<PreintegratedImuOdom>(m);
    const ImuOdomFactor f(0, 1, mp);
    const Eigen::VectorXd r = residualAt(f, blocksAt(si, b0, c0, sj, b, c, true));
    sum_r += r;
    sum_rr += r * r.transpose();
    if (run == 0) Sigma = m.residualCovariance();
  }
  const Eigen::Matrix<double, 19, 1> mean = sum_r / runs;
  const Eigen::Matrix<double, 19, 19> sample = (sum_rr - runs * mean * mean.transpose()) / (runs - 1);
  for (int i = 0; i < 19; ++i) {
    INFO("entry " << i << " sample " << sample(i, i) << " propagated " << Sigma(i, i));
    CHECK(sample(i, i) / Sigma(i, i) > 0.9);
    CHECK(sample(i, i) / Sigma(i, i) < 1.1);
    // The residual mean is the discretisation bias (< 1e-4, see the exactness test), small
    // against the noise: |mean| < 4 sample std / sqrt(N) + 1e-4.
    CHECK(std::abs(mean(i)) < 4.0 * std::sqrt(sample(i, i) / runs) + 1e-4);
  }
  // The alpha-beta correlation the propagation predicts is reproduced too (x axis, +-0.05:
  // the std of a sample correlation is (1 - rho^2)/sqrt(N) < 0.023).
  const double rho_s = sample(0, 3) / std::sqrt(sample(0, 0) * sample(3, 3));
  const double rho_p = Sigma(0, 3) / std::sqrt(Sigma(0, 0) * Sigma(3, 3));
  CHECK(rho_s == Approx(rho_p).margin(0.05));
}

TEST_CASE("standstill and short intervals give a zero residual and a well-conditioned noise model",
          "[factors][preintegration]") {
  // At standstill (zero speed) the residual at the true state is exact to round-off (constant
  // readings integrate exactly), and the 19x19 covariance is positive definite with a bounded
  // correlation condition number, for 1 s and for a single 2.5 ms step.
  const Rig rig = testRig();
  const Trajectory still(rig, 1.0, trueBias(), 1.0, true);
  for (int n : {400, 1}) {
    INFO("samples " << n);
    auto m = preintegrate(still, paramsFor(rig), 0.0, n, 400.0, trueBias(), 1.0);
    ImuOdomFactor f(0, 1, m);  // NoiseModel::covariance throws if Sigma is not SPD
    const State s = still.state(0.0);
    const Eigen::VectorXd r = residualAt(f, blocksAt(s, trueBias(), 1.0, s, trueBias(), 1.0, true));
    INFO("r = " << r.transpose());
    CHECK(r.cwiseAbs().maxCoeff() < 1e-9);
    INFO("phi_unscaled = " << m->phiUnscaled().transpose());
    CHECK(m->phiUnscaled().norm() < 1e-12);  // zero speed integrates no displacement
    const Eigen::MatrixXd S = m->residualCovariance();
    const Eigen::VectorXd d = S.diagonal().cwiseSqrt().cwiseInverse();
    const Eigen::MatrixXd corr = d.asDiagonal() * S * d.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(corr);
    const double cond = es.eigenvalues().maxCoeff() / es.eigenvalues().minCoeff();
    INFO("correlation condition number " << cond);
    CHECK(es.eigenvalues().minCoeff() > 0.0);
    // Correlations bounded away from +-1 (alpha-beta is sqrt(3)/2 per step): a singular or
    // near-singular model (e.g. rank-3 (alpha, beta) for one step) would give 1e8 and more.
    CHECK(cond < 1e3);
    // Whitened residual is finite.
    std::vector<const double*> ptrs;
    const auto blocks = blocksAt(s, trueBias(), 1.0, s, trueBias(), 1.0, true);
    for (const auto& b : blocks) ptrs.push_back(b.data());
    Eigen::VectorXd rw(19);
    REQUIRE(f.evaluateWhitened(ptrs.data(), rw.data(), nullptr));
    CHECK(rw.allFinite());
  }
}

TEST_CASE("backward motion: negative speed integrates the displacement of O backward", "[factors][preintegration]") {
  // Moving backward, the odometer speed is negative and phi points against x_o: the predicted
  // displacement of O (with both lever-arm terms) matches c * phi, and the paper's single-lever
  // form would leave an error of the order of the lever arm.
  const Rig rig = testRig();
  const double c = 1.05;
  const Trajectory tr(rig, -1.0, trueBias(), c);
  auto m = preintegrate(tr, paramsFor(rig), 0.0, 400, 400.0, trueBias(), c);
  const State si = tr.state(0.0), sj = tr.state(1.0);
  const Vector3d phi_o = (si.R_w_b * rig.R_b_o).transpose() * si.R_w_b * m->phiUnscaled();  // in O_i
  CHECK(phi_o.x() < -7.0);  // ~8 m backward along x_o
  const Vector3d disp_O = si.R_w_b.transpose() * (sj.p_w_b + sj.R_w_b * rig.p_b_o - si.p_w_b - si.R_w_b * rig.p_b_o);
  CHECK((disp_O - c * m->phiUnscaled()).norm() < 1e-4);
  const Vector3d paper_form = si.R_w_b.transpose() * (sj.p_w_b - si.p_w_b + sj.R_w_b * rig.p_b_o);
  CHECK((paper_form - c * m->phiUnscaled()).norm() > 1.0);
}

TEST_CASE("relinearization re-integrates outside evaluate and leaves the original factor unchanged",
          "[factors][preintegration]") {
  const Rig rig = testRig();
  const Trajectory tr(rig, 1.0, trueBias(), 1.0);
  auto m = preintegrate(tr, paramsFor(rig), 0.0, 200, 400.0, Vector6d::Zero(), 1.0);
  ImuOdomFactor f(0, 1, m);
  Vector6d small = Vector6d::Zero(), large = Vector6d::Zero();
  small(0) = 0.5 * m->params().repropagate_accel_bias_threshold;
  large(4) = 2.0 * m->params().repropagate_gyro_bias_threshold;
  CHECK_FALSE(f.needsRelinearization(small));
  CHECK(f.needsRelinearization(large));
  const auto blocks = blocksAt(tr.state(0.0), trueBias(), 1.0, tr.state(0.5), trueBias(), 1.0, true);
  const Eigen::VectorXd r_before = residualAt(f, blocks);
  auto f2 = f.relinearized(trueBias(), 1.0);
  auto direct = preintegrate(tr, paramsFor(rig), 0.0, 200, 400.0, trueBias(), 1.0);
  ImuOdomFactor f_direct(0, 1, direct);
  CHECK((residualAt(*f2, blocks) - residualAt(f_direct, blocks)).norm() < 1e-12);
  CHECK((residualAt(f, blocks) - r_before).norm() == 0.0);
  CHECK(f2->measurement().biasLin() == trueBias());
  // Bad samples are refused, not integrated: the measurement is unchanged.
  PreintegratedImuOdom bad(*m);
  const Readings rr = tr.readings(0.6);
  CHECK_FALSE(bad.integrate(0.0, rr.acc_b, rr.gyro_b, rr.speed_o));
  CHECK_FALSE(bad.integrate(-0.0025, rr.acc_b, rr.gyro_b, rr.speed_o));
  CHECK_FALSE(bad.integrate(0.0025, Vector3d(NAN, 0.0, 0.0), rr.gyro_b, rr.speed_o));
  CHECK(bad.numSamples() == m->numSamples());
  CHECK(bad.deltaT() == m->deltaT());
  CHECK(bad.integrate(0.0025, rr.acc_b, rr.gyro_b, rr.speed_o));
  CHECK(f.measurement().biasLin() == Vector6d::Zero());
  // Re-integrated at the true bias the residual is the discretisation error only; the
  // first-order correction from zero bias leaves a larger, second-order error.
  CHECK(residualAt(*f2, blocks).norm() < residualAt(f, blocks).norm());
}

TEST_CASE("small solve: four keyframes chained by preintegration recover the truth", "[factors][preintegration]") {
  // Keyframes at 0, 0.5, 1.0, 1.5 s on the forward trajectory, exact readings at 400 Hz,
  // measurements linearized at zero bias (true bias is not zero), priors on state 0, all other
  // states perturbed. After a solve and one relinearization at the estimate, the states match
  // the truth to the discretisation error (< 1e-4 m / rad / m/s per the exactness test).
  const Rig rig = testRig();
  const double c_true = 1.03;
  const Trajectory tr(rig, 1.0, trueBias(), c_true);
  const int K = 4;
  const double step_s = 0.5;
  std::vector<State> truth;
  for (int i = 0; i < K; ++i) truth.push_back(tr.state(i * step_s));

  raillomer::FactorGraph graph;
  std::vector<std::shared_ptr<ImuOdomFactor>> imu;
  for (int i = 0; i + 1 < K; ++i) {
    imu.push_back(std::make_shared<ImuOdomFactor>(
        i, i + 1, preintegrate(tr, paramsFor(rig), i * step_s, 200, 400.0, Vector6d::Zero(), 1.0)));
  }
  Eigen::Isometry3d T0 = Eigen::Isometry3d::Identity();
  T0.linear() = truth[0].R_w_b;
  T0.translation() = truth[0].p_w_b;
  auto addPriors = [&](raillomer::FactorGraph& g) {
    g.add(std::make_shared<PosePrior>(X(0), T0, 1e-3));
    g.add(std::make_shared<VectorPrior>(V(0), truth[0].v_w, 1e-3));
    g.add(std::make_shared<VectorPrior>(B(0), trueBias(), 1e-4));
    g.add(std::make_shared<VectorPrior>(C(0), Eigen::VectorXd::Constant(1, c_true), 1e-4));
  };
  addPriors(graph);
  for (const auto& f : imu) graph.add(f);

  Values values;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> N01(0.0, 1.0);
  for (int i = 0; i < K; ++i) {
    const double s = (i == 0) ? 0.1 : 1.0;
    State x = truth[i];
    x.p_w_b += s * 0.3 * Vector3d(N01(rng), N01(rng), N01(rng));
    x.R_w_b = x.R_w_b * so3::exp<double>(Vector3d(s * 0.05 * N01(rng), s * 0.05 * N01(rng), s * 0.05 * N01(rng)));
    x.v_w += s * 0.2 * Vector3d(N01(rng), N01(rng), N01(rng));
    Vector6d b = trueBias();
    b.head<3>() += s * 0.02 * Vector3d(N01(rng), N01(rng), N01(rng));
    b.tail<3>() += s * 0.002 * Vector3d(N01(rng), N01(rng), N01(rng));
    insertState(values, i, x, b, c_true + s * 0.02 * N01(rng));
  }
  const raillomer::SolverOptions opt = smallSolveOptions(1e-12);
  const auto s1 = graph.solve(values, opt);
  INFO(s1.report);
  REQUIRE(s1.usable);

  // Relinearize at the estimate (the policy: outside the solve) and solve again.
  raillomer::FactorGraph graph2;
  addPriors(graph2);
  for (int i = 0; i + 1 < K; ++i) {
    const Eigen::VectorXd b = values.vector(B(i));
    graph2.add(imu[i]->relinearized(b, values.vector(C(i))(0)));
  }
  const auto s2 = graph2.solve(values, opt);
  INFO(s2.report);
  REQUIRE(s2.usable);
  for (int i = 0; i < K; ++i) {
    INFO("keyframe " << i);
    const Eigen::Isometry3d T = values.pose(X(i));
    CHECK((T.translation() - truth[i].p_w_b).norm() < 1e-4);
    CHECK(so3::log<double>(Matrix3d(truth[i].R_w_b.transpose() * T.rotation())).norm() < 1e-5);
    CHECK((values.vector(V(i)) - truth[i].v_w).norm() < 1e-4);
    CHECK((values.vector(B(i)) - trueBias()).norm() < 1e-3);
    CHECK(std::abs(values.vector(C(i))(0) - c_true) < 1e-4);
  }
}

namespace {

// Keyframes every 0.1 s over 2 s, poses held at the truth by stiff priors (what scan-to-map
// registration does at standstill and while moving), velocities and biases free, a loose prior
// c = 1 +- 0.05 on the first scale, odometer readings with white noise 0.02 m/s per 400 Hz sample
// (the simulator's wheel: +-0.02 m/s around 0 at standstill). Returns the solved scale at the end.
double solvedScaleWithNoisyOdometer(bool standstill, double c_true, bool* usable) {
  const Rig rig = testRig();
  const Trajectory tr(rig, 1.0, trueBias(), c_true, standstill);
  const int K = 21, steps = 40;
  const double rate = 400.0, dt = 1.0 / rate, speed_sigma = 0.02;
  ImuOdomParams params = paramsFor(rig);
  params.odom_speed_noise_density = speed_sigma * std::sqrt(dt);  // sigma per sample -> density
  std::mt19937_64 rng(2024);
  std::normal_distribution<double> noise(0.0, speed_sigma);
  raillomer::FactorGraph graph;
  Values values;
  for (int i = 0; i < K; ++i) {
    const State x = tr.state(0.1 * i);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = x.R_w_b;
    T.translation() = x.p_w_b;
    graph.add(std::make_shared<PosePrior>(X(i), T, 1e-5));
    insertState(values, i, x, trueBias(), 1.0);
  }
  graph.add(std::make_shared<VectorPrior>(B(0), trueBias(), 1e-4));
  graph.add(std::make_shared<VectorPrior>(C(0), Eigen::VectorXd::Constant(1, 1.0), 0.05));
  for (int i = 0; i + 1 < K; ++i) {
    const double t0 = 0.1 * i;
    Readings r = tr.readings(t0);
    auto m = std::make_shared<PreintegratedImuOdom>(params, trueBias(), 1.0, r.acc_b, r.gyro_b,
                                                    r.speed_o + noise(rng));
    for (int k = 1; k <= steps; ++k) {
      r = tr.readings(t0 + k * dt);
      REQUIRE(m->integrate(dt, r.acc_b, r.gyro_b, r.speed_o + noise(rng)));
    }
    graph.add(std::make_shared<ImuOdomFactor>(i, i + 1, m));
  }
  const raillomer::SolverOptions opt = smallSolveOptions(1e-14);
  const auto summary = graph.solve(values, opt);
  *usable = summary.usable;
  return values.vector(C(K - 1))(0);
}

}  // namespace

TEST_CASE("standstill leaves the odometer scale at its prior and motion still estimates it",
          "[factors][preintegration]") {
  // Errors in variables: with r_phi = D - c phi_c, d r / d c = -phi_c is the MEASURED integral,
  // pure noise at standstill, and least squares pulls c towards 0. Over these 20 intervals the
  // noise carries about (phi / sigma_phi)^2 ~ 1 unit of such spurious information each against the
  // prior's 1 / 0.05^2 = 400: c would settle near 400 / 420 = 0.95. The measured-units residual
  // takes d r / d c from the states (D = 0 at standstill), so c keeps its prior. Tolerance 1e-3:
  // 1/50 of that shrinkage; the poses are held to 1e-5 m, so D / sigma_phi (3e-4 m per interval)
  // leaves c within ~1e-4 of the prior.
  bool usable = false;
  const double c_still = solvedScaleWithNoisyOdometer(true, 1.03, &usable);
  REQUIRE(usable);
  INFO("scale after 2 s of standstill: " << c_still);
  CHECK(std::abs(c_still - 1.0) < 1e-3);
  // Moving at ~8 m/s the same noisy readings and held poses determine c: 16 m of travel with
  // ~3e-4 m of odometer noise per 0.8 m interval gives sigma_c ~ 1e-4; tolerance 1e-3.
  const double c_moving = solvedScaleWithNoisyOdometer(false, 1.03, &usable);
  REQUIRE(usable);
  INFO("scale after 2 s at ~8 m/s: " << c_moving);
  CHECK(std::abs(c_moving - 1.03) < 1e-3);
}

TEST_CASE("evaluate and per-sample integrate do not allocate", "[factors][preintegration]") {
  const Rig rig = testRig();
  const Trajectory tr(rig, 1.0, trueBias(), 1.0);
  for (bool odometer : {true, false}) {
    INFO((odometer ? "IMU+ODO" : "IMU-only"));
    ImuOdomParams p = paramsFor(rig, odometer);
    auto mm = preintegrate(tr, p, 0.0, 400, 400.0, Vector6d::Zero(), 1.0);
    ImuOdomFactor f(0, 1, mm);
    const auto blocks = blocksAt(tr.state(0.0), trueBias(), 1.0, tr.state(1.0), trueBias(), 1.0, odometer);
    std::vector<const double*> ptrs;
    for (const auto& b : blocks) ptrs.push_back(b.data());
    std::vector<std::vector<double>> jac(f.numBlocks());
    std::vector<double*> jptrs;
    for (int b = 0; b < f.numBlocks(); ++b) {
      jac[b].resize(f.residualDim() * f.tangentDim(b));
      jptrs.push_back(jac[b].data());
    }
    std::vector<double> r(f.residualDim());
    const Readings r0 = tr.readings(0.0), r1 = tr.readings(0.0025);
    PreintegratedImuOdom fresh(p, Vector6d::Zero(), 1.0, r0.acc_b, r0.gyro_b, r0.speed_o);  // reserves

    g_allocations = 0;
    g_count_allocations = true;
    const bool ok = f.evaluate(ptrs.data(), r.data(), jptrs.data());
    for (int k = 0; k < 100; ++k) fresh.integrate(0.0025, r1.acc_b, r1.gyro_b, r1.speed_o);
    g_count_allocations = false;
    REQUIRE(ok);
    CHECK(g_allocations == 0);
  }
  // The counter itself works (so the check above can fail).
  g_allocations = 0;
  g_count_allocations = true;
  std::vector<double>* v = new std::vector<double>(100);
  g_count_allocations = false;
  delete v;
  CHECK(g_allocations >= 1);
}

TEST_CASE("invalid preintegration parameters are rejected naming the parameter", "[factors][preintegration]") {
  const Rig rig = testRig();
  const Vector3d a(0.0, 0.0, 9.81), w = Vector3d::Zero();
  auto messageFor = [&](const ImuOdomParams& p) -> std::string {
    try {
      PreintegratedImuOdom m(p, Vector6d::Zero(), 1.0, a, w, 0.0);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  ImuOdomParams p = paramsFor(rig);
  CHECK(messageFor(p).empty());
  p.gyro_noise_density = -1.0;
  CHECK_THAT(messageFor(p), Catch::Contains("gyro_noise_density"));
  p = paramsFor(rig);
  p.gravity_mps2 = -9.81;
  CHECK_THAT(messageFor(p), Catch::Contains("gravity_mps2"));
  p = paramsFor(rig);
  p.R_b_o = 1.01 * rig.R_b_o;
  CHECK_THAT(messageFor(p), Catch::Contains("R_b_o"));
  p = paramsFor(rig);
  p.R_b_o = -rig.R_b_o;  // orthonormal but a reflection
  CHECK_THAT(messageFor(p), Catch::Contains("R_b_o"));
}
