// Tests of detail::AnchoredPoint (factors/src/anchored_point.h), the inverse-depth landmark that
// VisualPointFactor and LidarDepthFactor share: the homogeneous point h against the point
// computed from the poses, and chainJacobians against central differences of D h through the
// blocks' manifolds (pose: the project's Plus, right perturbation; rho: plain addition).
#include <cmath>
#include <random>
#include <vector>

#include "anchored_point.h"
#include "raillomer/graph/manifold.h"
#include "raillomer/graph/values.h"
#include "vision_test_util.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using raillomer::factors::detail::AnchoredPoint;
using raillomer::test::makePose;
using raillomer::test::randn3;
using raillomer::test::randomRotation;
using raillomer::test::uniform;

struct Case {
  Eigen::Matrix<double, 7, 1> x_a, x_j, x_bc;
  double rho = 0.0;
  Eigen::Isometry3d T_b_c;
  Eigen::Vector3d u_a;
};

// Anchor and observer keyframes up to 10 m apart with rotations up to 1 rad, a camera mounting
// with rotation up to 1 rad, a bearing within ~40 deg of the axis, depth 2-80 m.
Case randomCase(std::mt19937_64& rng) {
  Case c;
  const Eigen::Isometry3d T_w_a = makePose(randomRotation(rng, 1.0), 5.0 * randn3(rng));
  const Eigen::Isometry3d T_w_j = makePose(randomRotation(rng, 1.0), T_w_a.translation() + 3.0 * randn3(rng));
  c.T_b_c = makePose(randomRotation(rng, 1.0), randn3(rng));
  c.x_a = raillomer::poseToAmbient(T_w_a);
  c.x_j = raillomer::poseToAmbient(T_w_j);
  c.x_bc = raillomer::poseToAmbient(c.T_b_c);
  c.rho = 1.0 / uniform(rng, 2.0, 80.0);
  c.u_a = Eigen::Vector3d(uniform(rng, -0.8, 0.8), uniform(rng, -0.8, 0.8), 1.0);
  return c;
}

Eigen::Vector3d hOf(const Case& c, bool estimate_extrinsic) {
  const double* p[4] = {c.x_a.data(), c.x_j.data(), &c.rho, c.x_bc.data()};
  return AnchoredPoint(p, estimate_extrinsic, c.T_b_c, c.u_a).h;
}

}  // namespace

TEST_CASE("anchored point: h is rho times the point in camera j, with the extrinsic fixed or as a block",
          "[factors]") {
  std::mt19937_64 rng(71);
  for (int k = 0; k < 200; ++k) {
    const Case c = randomCase(rng);
    Eigen::Isometry3d T_w_a, T_w_j;
    T_w_a.fromPositionOrientationScale(c.x_a.head<3>(), Eigen::Quaterniond(c.x_a.tail<4>()), Eigen::Vector3d::Ones());
    T_w_j.fromPositionOrientationScale(c.x_j.head<3>(), Eigen::Quaterniond(c.x_j.tail<4>()), Eigen::Vector3d::Ones());
    // The landmark in W from the anchor camera, then in camera j.
    const Eigen::Vector3d p_w = T_w_a * (c.T_b_c * Eigen::Vector3d(c.u_a / c.rho));
    const Eigen::Vector3d p_cj = (T_w_j * c.T_b_c).inverse() * p_w;
    // Coordinates up to ~100 m: 1e-12 relative is ~100 ulps of the longer chain.
    CHECK((hOf(c, false) - c.rho * p_cj).norm() <= 1e-12 * c.rho * p_cj.norm());
    CHECK((hOf(c, true) - hOf(c, false)).norm() <= 1e-12 * hOf(c, false).norm());
  }
}

TEST_CASE("anchored point: chainJacobians equal central differences of D h on every block", "[factors]") {
  std::mt19937_64 rng(72);
  const raillomer::Manifold& pose = *raillomer::manifolds::pose();
  for (int k = 0; k < 150; ++k) {
    const Case c = randomCase(rng);
    const bool extrinsic = k % 2 == 1;
    Eigen::Matrix3d D3 = Eigen::Matrix3d::Random();  // a generic dr/dh with 3 rows
    const Eigen::RowVector3d D1 = Eigen::RowVector3d::Random();  // and with 1 row (LidarDepth)
    const double* p[4] = {c.x_a.data(), c.x_j.data(), &c.rho, c.x_bc.data()};
    const AnchoredPoint ap(p, extrinsic, c.T_b_c, c.u_a);
    std::vector<double> J3a(18), J3j(18), J3r(3), J3e(18), J1a(6), J1j(6), J1r(1), J1e(6);
    double* j3[4] = {J3a.data(), J3j.data(), J3r.data(), J3e.data()};
    double* j1[4] = {J1a.data(), J1j.data(), J1r.data(), J1e.data()};
    ap.chainJacobians<3>(D3, c.u_a, extrinsic, j3);
    ap.chainJacobians<1>(D1, c.u_a, extrinsic, j1);
    // Central differences through the manifold Plus; step 1e-6 in tangent units: truncation
    // ~1e-12 relative for these smooth maps, round-off ~1e-10 of |h| / step.
    const double step = 1e-6;
    auto numeric = [&](int block, int dim) {
      Eigen::Matrix<double, 3, Eigen::Dynamic> N(3, dim);
      for (int d = 0; d < dim; ++d) {
        Case plus = c, minus = c;
        Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
        delta[d] = step;
        if (block == 2) {
          plus.rho += step;
          minus.rho -= step;
        } else {
          Eigen::Matrix<double, 7, 1>* xp = block == 0 ? &plus.x_a : block == 1 ? &plus.x_j : &plus.x_bc;
          Eigen::Matrix<double, 7, 1>* xm = block == 0 ? &minus.x_a : block == 1 ? &minus.x_j : &minus.x_bc;
          const Eigen::Matrix<double, 7, 1> x0 = *xp;
          pose.Plus(x0.data(), delta.data(), xp->data());
          delta[d] = -step;
          pose.Plus(x0.data(), delta.data(), xm->data());
        }
        N.col(d) = (hOf(plus, extrinsic) - hOf(minus, extrinsic)) / (2.0 * step);
      }
      return N;
    };
    const double scale = ap.h.norm() + 1.0;
    const double tol = 1e-8 * scale;  // round-off 1e-10 and truncation 1e-12 above, D entries in [-1, 1]
    INFO("case " << k << ", extrinsic " << extrinsic);
    const int blocks = extrinsic ? 4 : 3;
    for (int b = 0; b < blocks; ++b) {
      const int dim = b == 2 ? 1 : 6;
      const Eigen::MatrixXd N = numeric(b, dim);
      const Eigen::MatrixXd J3 = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          j3[b], 3, dim);
      const Eigen::MatrixXd J1 = Eigen::Map<const Eigen::Matrix<double, 1, Eigen::Dynamic, Eigen::RowMajor>>(j1[b], 1, dim);
      INFO("block " << b);
      CHECK((J3 - D3 * N).cwiseAbs().maxCoeff() <= tol);
      CHECK((J1 - D1 * N).cwiseAbs().maxCoeff() <= tol);
    }
  }
}

TEST_CASE("anchored point: null Jacobian entries are skipped", "[factors]") {
  std::mt19937_64 rng(73);
  const Case c = randomCase(rng);
  const double* p[4] = {c.x_a.data(), c.x_j.data(), &c.rho, c.x_bc.data()};
  const AnchoredPoint ap(p, true, c.T_b_c, c.u_a);
  std::vector<double> Jj(6, -7.0);
  double* j[4] = {nullptr, Jj.data(), nullptr, nullptr};
  ap.chainJacobians<1>(Eigen::RowVector3d(0.3, -0.2, 0.9), c.u_a, true, j);
  bool written = false;
  for (double v : Jj) written = written || v != -7.0;
  CHECK(written);  // the one requested block is filled, and nothing dereferenced a null entry
}
