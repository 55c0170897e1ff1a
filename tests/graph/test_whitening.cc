// Whitening in one pass and the adapter's fast paths: NoiseModel::whitenJacobian on wide
// (side-by-side) Jacobians for every structure of R, and FactorCostFunction's ambient Jacobians
// against their definition R J_tangent MinusJacobian(x) for every noise kind, manifold kind and
// subset of requested blocks.
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "raillomer/graph/ceres_adapter.h"
#include "raillomer/graph/manifold.h"
#include "raillomer/graph/noise_model.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

// Ceres headers bring glog, whose CHECK() replaces Catch's: this file uses REQUIRE only.

namespace {

using namespace raillomer;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Whitening and the ambient map are products of order-one entries (dimension <= 23 here):
// round-off only, ~1e-15 relative; 1e-12 leaves margin and still catches any wrong entry or
// index, which is off by O(1).
constexpr double kProductTol = 1e-12;

RowMat randomMatrix(std::mt19937_64& rng, int rows, int cols) {
  std::normal_distribution<double> n(0.0, 1.0);
  RowMat M(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) M(i, j) = n(rng);
  return M;
}

double maxAbs(const RowMat& M) { return M.size() ? M.cwiseAbs().maxCoeff() : 0.0; }

// One model of each structure the whitening kernel distinguishes.
std::vector<NoiseModelPtr> modelsOfDim(std::mt19937_64& rng, int dim) {
  std::vector<NoiseModelPtr> models;
  models.push_back(NoiseModel::isotropic(dim, 0.3));
  Eigen::VectorXd sigmas(dim);
  for (int i = 0; i < dim; ++i) sigmas[i] = 0.1 + 0.05 * i;
  models.push_back(NoiseModel::diagonal(sigmas));
  const RowMat A = randomMatrix(rng, dim, dim);
  const Eigen::MatrixXd cov = A * A.transpose() + 0.5 * Eigen::MatrixXd::Identity(dim, dim);
  models.push_back(NoiseModel::covariance(cov));  // lower triangular R
  const Eigen::MatrixXd upper = Eigen::MatrixXd(A.triangularView<Eigen::Upper>()) + 3.0 * Eigen::MatrixXd::Identity(dim, dim);
  models.push_back(NoiseModel::sqrtInformation(upper));
  models.push_back(NoiseModel::sqrtInformation(Eigen::MatrixXd(A) + 3.0 * Eigen::MatrixXd::Identity(dim, dim)));
  return models;
}

// A factor with one block of every kind the adapter maps differently (pose, rotation, two
// generic manifolds, Euclidean of sizes 1 and 3). Its residual and tangent Jacobians are fixed
// random matrices scaled by the first pose coordinate: only the adapter's bookkeeping is under
// test, not a derivative.
class AllKindsFactor final : public Factor {
 public:
  AllKindsFactor(int residual_dim, NoiseModelPtr noise, std::uint64_t seed)
      : Factor({1, 2, 3, 4, 5, 6},
               {manifolds::pose(), manifolds::vector(3), manifolds::rotation(), manifolds::unitVector(),
                manifolds::vector(1), manifolds::line()},
               residual_dim, std::move(noise)) {
    std::mt19937_64 rng(seed);
    r0_ = randomMatrix(rng, residual_dim, 1);
    for (int i = 0; i < numBlocks(); ++i) J_.push_back(randomMatrix(rng, residual_dim, tangentDim(i)));
  }
  std::string name() const override { return "all_kinds"; }
  bool evaluate(const double* const* parameters, double* residual, double** jacobians) const override {
    const double s = 1.0 + parameters[0][0];
    for (int r = 0; r < residualDim(); ++r) residual[r] = s * r0_(r, 0);
    if (!jacobians) return true;
    for (int i = 0; i < numBlocks(); ++i) {
      if (!jacobians[i]) continue;
      Eigen::Map<RowMat>(jacobians[i], residualDim(), tangentDim(i)) = s * J_[i];
    }
    return true;
  }

 private:
  RowMat r0_;
  std::vector<RowMat> J_;
};

// Checks the adapter at one point against R r and (R J_t) MinusJacobian(x), for every subset of
// requested blocks (bit i of mask: block i requested); blocks not requested stay untouched.
void checkAdapter(const Factor& f, const std::vector<std::vector<double>>& x) {
  const FactorCostFunction cost(std::shared_ptr<const Factor>(&f, [](const Factor*) {}));
  const int nr = f.residualDim();
  const int nb = f.numBlocks();
  std::vector<const double*> params;
  for (const auto& v : x) params.push_back(v.data());
  // Expected values from the definition, with the manifolds' own MinusJacobian.
  std::vector<RowMat> Jt(nb);
  std::vector<double*> pt(nb);
  for (int i = 0; i < nb; ++i) {
    Jt[i].resize(nr, f.tangentDim(i));
    pt[i] = Jt[i].data();
  }
  RowMat r(nr, 1);
  REQUIRE(f.evaluate(params.data(), r.data(), pt.data()));
  const Eigen::MatrixXd R = f.noise() ? f.noise()->sqrtInformationMatrix() : Eigen::MatrixXd::Identity(nr, nr);
  const RowMat r_expected = R * r;
  std::vector<RowMat> Ja_expected(nb);
  for (int i = 0; i < nb; ++i) {
    RowMat M(f.tangentDim(i), f.ambientDim(i));
    REQUIRE(f.manifold(i).MinusJacobian(params[i], M.data()));
    Ja_expected[i] = (R * Jt[i]) * M;
  }
  RowMat r_nojac(nr, 1);
  REQUIRE(cost.Evaluate(params.data(), r_nojac.data(), nullptr));
  // Factor::evaluateWhitened (marginalization, linearization) gives R r and R J_t, for all
  // blocks at once and for a single one.
  for (int only = -1; only < nb; ++only) {
    std::vector<RowMat> Jw(nb);
    std::vector<double*> pw(nb);
    for (int i = 0; i < nb; ++i) {
      Jw[i].setConstant(nr, f.tangentDim(i), 42.0);
      pw[i] = only < 0 || only == i ? Jw[i].data() : nullptr;
    }
    RowMat rw(nr, 1);
    REQUIRE(f.evaluateWhitened(params.data(), rw.data(), pw.data()));
    REQUIRE(maxAbs(rw - r_expected) <= kProductTol * (1.0 + maxAbs(r_expected)));
    for (int i = 0; i < nb; ++i) {
      INFO("evaluateWhitened, only " << only << ", block " << i);
      if (pw[i]) {
        const RowMat expected = R * Jt[i];
        REQUIRE(maxAbs(Jw[i] - expected) <= kProductTol * (1.0 + maxAbs(expected)));
      } else {
        REQUIRE(maxAbs(Jw[i] - RowMat::Constant(nr, f.tangentDim(i), 42.0)) == 0.0);
      }
    }
  }
  REQUIRE(maxAbs(r_nojac - r_expected) <= kProductTol * (1.0 + maxAbs(r_expected)));
  for (int mask = 0; mask < (1 << nb); ++mask) {
    std::vector<RowMat> Ja(nb);
    std::vector<double*> pa(nb);
    for (int i = 0; i < nb; ++i) {
      Ja[i].setConstant(nr, f.ambientDim(i), 42.0);
      pa[i] = (mask >> i) & 1 ? Ja[i].data() : nullptr;
    }
    RowMat ra(nr, 1);
    REQUIRE(cost.Evaluate(params.data(), ra.data(), pa.data()));
    INFO("mask " << mask);
    REQUIRE(maxAbs(ra - r_expected) <= kProductTol * (1.0 + maxAbs(r_expected)));
    for (int i = 0; i < nb; ++i) {
      INFO("block " << i);
      if ((mask >> i) & 1) {
        REQUIRE(maxAbs(Ja[i] - Ja_expected[i]) <= kProductTol * (1.0 + maxAbs(Ja_expected[i])));
      } else {
        REQUIRE(maxAbs(Ja[i] - RowMat::Constant(nr, f.ambientDim(i), 42.0)) == 0.0);
      }
    }
  }
}

std::vector<double> unitQuaternion(std::mt19937_64& rng) {
  const RowMat q = randomMatrix(rng, 4, 1);
  const double n = q.norm();
  return {q(0) / n, q(1) / n, q(2) / n, q(3) / n};
}

}  // namespace

TEST_CASE("whitenJacobian on side-by-side blocks equals R J for every structure and width", "[graph][noise]") {
  std::mt19937_64 rng(401);
  // Widths around the kernel's 4-row passes and vector widths, up to the IMU factor's 32 columns
  // and beyond; dimensions from scalar to beyond the IMU factor's 19.
  for (const int dim : {1, 2, 3, 5, 15, 19, 23}) {
    for (const auto& model : modelsOfDim(rng, dim)) {
      const Eigen::MatrixXd& R = model->sqrtInformationMatrix();
      for (const int cols : {1, 2, 3, 4, 5, 7, 8, 9, 16, 32, 41}) {
        const RowMat J = randomMatrix(rng, dim, cols);
        RowMat Jw = J;
        model->whitenJacobian(Jw.data(), cols);
        const RowMat expected = R * J;
        INFO(model->describe() << " cols " << cols);
        REQUIRE(maxAbs(Jw - expected) <= kProductTol * (1.0 + maxAbs(expected)));
      }
      RowMat r = randomMatrix(rng, dim, 1);
      const RowMat expected_r = R * r;
      model->whitenResidual(r.data());
      REQUIRE(maxAbs(r - expected_r) <= kProductTol * (1.0 + maxAbs(expected_r)));
    }
  }
}

TEST_CASE("triangular square-root information is detected, the others are not", "[graph][noise]") {
  // A triangular R is applied in place (no scratch); what the kernel reads must still be R: a
  // single entry in the other triangle makes the model dense, and its product must include it.
  Eigen::MatrixXd R = Eigen::MatrixXd::Identity(4, 4);
  R(3, 0) = 2.0;  // lower
  const auto lower = NoiseModel::sqrtInformation(R);
  R(0, 3) = -1.5;  // now neither triangle
  const auto dense = NoiseModel::sqrtInformation(R);
  RowMat J = RowMat::Zero(4, 2);
  J(0, 0) = 1.0;
  J(3, 1) = 1.0;
  RowMat Jl = J, Jd = J;
  lower->whitenJacobian(Jl.data(), 2);
  dense->whitenJacobian(Jd.data(), 2);
  REQUIRE(Jl(3, 0) == 2.0);   // R(3,0) * J(0,0)
  REQUIRE(Jl(0, 1) == 0.0);   // the upper entry is not there
  REQUIRE(Jd(0, 1) == -1.5);  // R(0,3) * J(3,1)
  REQUIRE(Jd(3, 0) == 2.0);
}

TEST_CASE("adapter: ambient Jacobians are R J_t MinusJacobian for every noise kind and block subset",
          "[graph][ceres_adapter]") {
  std::mt19937_64 rng(402);
  for (const int nr : {1, 6, 19}) {
    std::vector<NoiseModelPtr> models = modelsOfDim(rng, nr);
    models.push_back(nullptr);
    for (size_t m = 0; m < models.size(); ++m) {
      INFO("residual dim " << nr << " model " << (models[m] ? models[m]->describe() : "none"));
      const AllKindsFactor f(nr, models[m], 403 + m);
      const RowMat pos = randomMatrix(rng, 3, 1);
      const std::vector<double> q = unitQuaternion(rng);
      const std::vector<double> q_rot = unitQuaternion(rng);
      const std::vector<double> line = unitQuaternion(rng);
      const RowMat u = randomMatrix(rng, 3, 1);
      const double un = u.norm();
      const std::vector<std::vector<double>> x{{pos(0), pos(1), pos(2), q[0], q[1], q[2], q[3]},
                                               {0.3, -1.2, 2.0},
                                               q_rot,
                                               {u(0) / un, u(1) / un, u(2) / un},
                                               {0.7},
                                               {line[0], line[1], line[2], line[3], 0.4}};
      checkAdapter(f, x);
    }
  }
}

TEST_CASE("adapter: an all-Euclidean factor takes the direct path and whitens like the general one",
          "[graph][ceres_adapter]") {
  // Blocks vector(3) and vector(1) only: with isotropic/diagonal noise the factor writes into
  // Ceres' buffers directly, with a general R the blocks go side by side through one product.
  class EuclideanFactor final : public Factor {
   public:
    explicit EuclideanFactor(NoiseModelPtr noise)
        : Factor({7, 8}, {manifolds::vector(3), manifolds::vector(1)}, 5, std::move(noise)) {}
    std::string name() const override { return "euclidean"; }
    bool evaluate(const double* const* p, double* r, double** J) const override {
      for (int i = 0; i < 5; ++i) r[i] = (i + 1) * p[0][i % 3] - p[1][0] * p[1][0];
      if (!J) return true;
      for (int i = 0; i < 5; ++i) {
        if (J[0])
          for (int c = 0; c < 3; ++c) J[0][i * 3 + c] = c == i % 3 ? i + 1.0 : 0.0;
        if (J[1]) J[1][i] = -2.0 * p[1][0];
      }
      return true;
    }
  };
  std::mt19937_64 rng(404);
  std::vector<NoiseModelPtr> models = modelsOfDim(rng, 5);
  models.push_back(nullptr);
  for (const auto& model : models) {
    INFO((model ? model->describe() : "none"));
    checkAdapter(EuclideanFactor(model), {{0.5, -0.25, 2.0}, {1.5}});
  }
}
