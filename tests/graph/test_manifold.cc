// Manifold tests: Plus/Minus inverse pairs, PlusJacobian/MinusJacobian against central
// differences, minusJacobianWrtFirst, quaternion sign, Plücker lines and planes.
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>


#include "raillomer/graph/manifold.h"
#include "raillomer/graph/so3.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using raillomer::ManifoldPtr;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr double kPi = 3.14159265358979323846;
constexpr int kPoints = 120;  // random points per manifold (brief: >= 100)
// Largest rotation-like tangent step; the inverse pairs hold for angles below pi and 3 rad is
// as close as the brief asks for (Log is ill-conditioned only at pi itself).
constexpr double kMaxAngle = 3.0;
// Central-difference step. Truncation error O(h^2 |f'''|) ~ 1e-12 for these smooth maps of
// order-one curvature, round-off O(eps |f| / h) ~ 1e-10 for |f| <= ~10: numeric Jacobians are
// good to ~1e-9, so the 1e-7 tolerance below cannot hide a wrong entry (those are off by O(1)).
constexpr double kStep = 1e-6;
constexpr double kNumericTol = 1e-7;
// Closed-form identities (Minus(Plus(x, d), x) = d, M P = I) only lose round-off: a few dozen
// eps on order-ten values, far below 1e-9.
constexpr double kExactTol = 1e-9;

Eigen::Vector4d randomQuat(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector4d q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized();  // both hemispheres (w < 0 included) on purpose
}

Eigen::Vector3d randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

// A random rotation-vector step with angle uniform in [0, max_angle].
Eigen::Vector3d randomAngleStep(std::mt19937_64& rng, double max_angle) {
  std::uniform_real_distribution<double> u(0.0, max_angle);
  return u(rng) * randomUnit(rng);
}

// One manifold under test: how to draw points and tangent steps, and which ambient slices are
// quaternions (compared up to sign).
struct Case {
  std::string label;
  ManifoldPtr m;
  std::function<Eigen::VectorXd(std::mt19937_64&)> point;
  // scale in (0, 1]: 1 gives steps up to the largest allowed, small values give small steps.
  std::function<Eigen::VectorXd(std::mt19937_64&, double)> step;
  std::vector<int> quat_offsets;
};

std::vector<Case> allCases() {
  std::vector<Case> cases;
  cases.push_back({"pose", raillomer::manifolds::pose(),
                   [](std::mt19937_64& rng) {
                     std::normal_distribution<double> n(0.0, 10.0);
                     Eigen::VectorXd x(7);
                     x << n(rng), n(rng), n(rng), randomQuat(rng);
                     return x;
                   },
                   [](std::mt19937_64& rng, double scale) {
                     std::normal_distribution<double> n(0.0, 5.0 * scale);
                     Eigen::VectorXd d(6);
                     d << n(rng), n(rng), n(rng), randomAngleStep(rng, kMaxAngle * scale);
                     return d;
                   },
                   {3}});
  cases.push_back({"rotation", raillomer::manifolds::rotation(),
                   [](std::mt19937_64& rng) { return Eigen::VectorXd(randomQuat(rng)); },
                   [](std::mt19937_64& rng, double scale) {
                     return Eigen::VectorXd(randomAngleStep(rng, kMaxAngle * scale));
                   },
                   {0}});
  cases.push_back({"vector5", raillomer::manifolds::vector(5),
                   [](std::mt19937_64& rng) {
                     std::normal_distribution<double> n(0.0, 10.0);
                     Eigen::VectorXd x(5);
                     for (int i = 0; i < 5; ++i) x[i] = n(rng);
                     return x;
                   },
                   [](std::mt19937_64& rng, double scale) {
                     std::normal_distribution<double> n(0.0, 5.0 * scale);
                     Eigen::VectorXd d(5);
                     for (int i = 0; i < 5; ++i) d[i] = n(rng);
                     return d;
                   },
                   {}});
  cases.push_back({"unit3", raillomer::manifolds::unitVector(),
                   [](std::mt19937_64& rng) { return Eigen::VectorXd(randomUnit(rng)); },
                   [](std::mt19937_64& rng, double scale) {
                     std::uniform_real_distribution<double> a(0.0, kMaxAngle * scale), b(-kPi, kPi);
                     const double r = a(rng), t = b(rng);
                     return Eigen::VectorXd(Eigen::Vector2d(r * std::cos(t), r * std::sin(t)));
                   },
                   {}});
  cases.push_back({"line", raillomer::manifolds::line(),
                   [](std::mt19937_64& rng) {
                     std::normal_distribution<double> n(0.0, 5.0);
                     const Eigen::Vector3d p(n(rng), n(rng), n(rng));
                     const Eigen::Vector3d d = randomUnit(rng);
                     Eigen::VectorXd x(5);
                     raillomer::lineFromPlucker(p.cross(d), d, x.data());
                     return x;
                   },
                   [](std::mt19937_64& rng, double scale) {
                     std::uniform_real_distribution<double> u(-kMaxAngle * scale, kMaxAngle * scale);
                     Eigen::VectorXd d(4);
                     d << randomAngleStep(rng, kMaxAngle * scale), u(rng);
                     return d;
                   },
                   {0}});
  cases.push_back({"plane", raillomer::manifolds::plane(),
                   [](std::mt19937_64& rng) {
                     std::normal_distribution<double> n(0.0, 10.0);
                     Eigen::VectorXd x(4);
                     x << randomUnit(rng), n(rng);
                     return x;
                   },
                   [](std::mt19937_64& rng, double scale) {
                     std::uniform_real_distribution<double> a(0.0, kMaxAngle * scale), b(-kPi, kPi);
                     std::normal_distribution<double> n(0.0, 5.0 * scale);
                     const double r = a(rng), t = b(rng);
                     Eigen::VectorXd d(3);
                     d << r * std::cos(t), r * std::sin(t), n(rng);
                     return d;
                   },
                   {}});
  return cases;
}

// Ambient vector with every quaternion slice moved to the w >= 0 hemisphere.
Eigen::VectorXd canonical(const Case& c, Eigen::VectorXd x) {
  for (int o : c.quat_offsets)
    if (x[o + 3] < 0.0) x.segment<4>(o) = -x.segment<4>(o);
  return x;
}

Eigen::VectorXd plus(const Case& c, const Eigen::VectorXd& x, const Eigen::VectorXd& d) {
  Eigen::VectorXd y(c.m->AmbientSize());
  REQUIRE(c.m->Plus(x.data(), d.data(), y.data()));
  return y;
}

Eigen::VectorXd minus(const Case& c, const Eigen::VectorXd& y, const Eigen::VectorXd& x) {
  Eigen::VectorXd d(c.m->TangentSize());
  REQUIRE(c.m->Minus(y.data(), x.data(), d.data()));
  return d;
}

RowMat plusJacobian(const Case& c, const Eigen::VectorXd& x) {
  RowMat J(c.m->AmbientSize(), c.m->TangentSize());
  REQUIRE(c.m->PlusJacobian(x.data(), J.data()));
  return J;
}

RowMat minusJacobian(const Case& c, const Eigen::VectorXd& x) {
  RowMat J(c.m->TangentSize(), c.m->AmbientSize());
  REQUIRE(c.m->MinusJacobian(x.data(), J.data()));
  return J;
}

// Central difference of Plus(x, .) at d = 0 (ambient x tangent).
RowMat numericPlusJacobian(const Case& c, const Eigen::VectorXd& x) {
  const int nt = c.m->TangentSize();
  RowMat J(c.m->AmbientSize(), nt);
  for (int k = 0; k < nt; ++k) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(nt);
    d[k] = kStep;
    const Eigen::VectorXd yp = plus(c, x, d);
    d[k] = -kStep;
    const Eigen::VectorXd ym = plus(c, x, d);
    J.col(k) = (yp - ym) / (2.0 * kStep);
  }
  return J;
}

}  // namespace

TEST_CASE("Minus inverts Plus for small and large steps on every manifold", "[graph][manifold]") {
  std::mt19937_64 rng(101);
  for (const Case& c : allCases()) {
    for (double scale : {1e-4, 0.1, 1.0}) {
      for (int i = 0; i < kPoints; ++i) {
        const Eigen::VectorXd x = c.point(rng);
        const Eigen::VectorXd d = c.step(rng, scale);
        const Eigen::VectorXd back = minus(c, plus(c, x, d), x);
        INFO(c.label << " point " << i << " scale " << scale << " d = " << d.transpose()
                     << " Minus(Plus(x, d), x) = " << back.transpose());
        REQUIRE((back - d).cwiseAbs().maxCoeff() < kExactTol);
      }
    }
  }
}

TEST_CASE("Plus(x, Minus(y, x)) reaches y on every manifold", "[graph][manifold]") {
  std::mt19937_64 rng(102);
  for (const Case& c : allCases()) {
    for (int i = 0; i < kPoints; ++i) {
      const Eigen::VectorXd x = c.point(rng);
      // y a large step away from x (an independent random y can sit at the cut locus, where
      // Minus has no unique answer).
      const Eigen::VectorXd y = plus(c, x, c.step(rng, 1.0));
      const Eigen::VectorXd reached = plus(c, x, minus(c, y, x));
      INFO(c.label << " point " << i << "\n y = " << y.transpose() << "\n reached " << reached.transpose());
      REQUIRE((canonical(c, reached) - canonical(c, y)).cwiseAbs().maxCoeff() < kExactTol);
    }
  }
}

TEST_CASE("PlusJacobian equals the central difference of Plus at delta = 0", "[graph][manifold]") {
  std::mt19937_64 rng(103);
  for (const Case& c : allCases()) {
    for (int i = 0; i < kPoints; ++i) {
      const Eigen::VectorXd x = c.point(rng);
      const RowMat Ja = plusJacobian(c, x);
      const RowMat Jn = numericPlusJacobian(c, x);
      INFO(c.label << " point " << i << "\nanalytic\n" << Ja << "\nnumeric\n" << Jn);
      REQUIRE((Ja - Jn).cwiseAbs().maxCoeff() < kNumericTol);
    }
  }
}

TEST_CASE("MinusJacobian is the left inverse of PlusJacobian and the derivative of Minus", "[graph][manifold]") {
  std::mt19937_64 rng(104);
  for (const Case& c : allCases()) {
    const int na = c.m->AmbientSize();
    const int nt = c.m->TangentSize();
    const RowMat I = RowMat::Identity(nt, nt);
    for (int i = 0; i < kPoints; ++i) {
      const Eigen::VectorXd x = c.point(rng);
      const RowMat M = minusJacobian(c, x);
      const RowMat P = plusJacobian(c, x);
      INFO(c.label << " point " << i << " x = " << x.transpose() << "\nMinusJacobian\n" << M);
      // Ceres' requirement, exact up to round-off.
      REQUIRE((M * P - I).cwiseAbs().maxCoeff() < kExactTol);
      // Against the numeric derivative of Plus (so a Minus/Plus pair that agree with each other
      // but not with the true Plus would fail here).
      REQUIRE((M * numericPlusJacobian(c, x) - I).cwiseAbs().maxCoeff() < kNumericTol);
      // The ambient derivative of Minus(., x) at y = x, along every ambient axis (also off the
      // manifold: Minus is invariant to the scale of a quaternion or unit-vector argument, so its
      // true ambient derivative exists and MinusJacobian must equal it, radial column included).
      RowMat Mn(nt, na);
      for (int k = 0; k < na; ++k) {
        Eigen::VectorXd yp = x, ym = x;
        yp[k] += kStep;
        ym[k] -= kStep;
        Mn.col(k) = (minus(c, yp, x) - minus(c, ym, x)) / (2.0 * kStep);
      }
      INFO("numeric ambient d Minus(y, x) / dy at y = x\n" << Mn);
      REQUIRE((M - Mn).cwiseAbs().maxCoeff() < kNumericTol);
    }
  }
}

TEST_CASE("minusJacobianWrtFirst equals the central difference of Minus(Plus(x, d), x0)", "[graph][manifold]") {
  std::mt19937_64 rng(105);
  for (const Case& c : allCases()) {
    const int nt = c.m->TangentSize();
    for (int i = 0; i < kPoints; ++i) {
      const Eigen::VectorXd x0 = c.point(rng);
      // x up to 2/3 of the largest step from x0, where Minus(., x0) is smooth.
      const Eigen::VectorXd x = plus(c, x0, c.step(rng, 2.0 / 3.0));
      RowMat Ja(nt, nt);
      c.m->minusJacobianWrtFirst(x.data(), x0.data(), Ja.data());
      RowMat Jn(nt, nt);
      for (int k = 0; k < nt; ++k) {
        Eigen::VectorXd d = Eigen::VectorXd::Zero(nt);
        d[k] = kStep;
        const Eigen::VectorXd rp = minus(c, plus(c, x, d), x0);
        d[k] = -kStep;
        const Eigen::VectorXd rm = minus(c, plus(c, x, d), x0);
        Jn.col(k) = (rp - rm) / (2.0 * kStep);
      }
      INFO(c.label << " point " << i << "\nanalytic\n" << Ja << "\nnumeric\n" << Jn);
      // Jr^-1 grows like t / (2 sin(t/2)) ~ 1.5 at t = 2 rad; numeric error stays ~1e-9.
      REQUIRE((Ja - Jn).cwiseAbs().maxCoeff() < kNumericTol);
      // At x = x0 it is the identity for every manifold.
      RowMat J0(nt, nt);
      c.m->minusJacobianWrtFirst(x0.data(), x0.data(), J0.data());
      REQUIRE((J0 - RowMat::Identity(nt, nt)).cwiseAbs().maxCoeff() < kNumericTol);
    }
  }
}

TEST_CASE("Rotation and pose manifolds treat q and -q as the same rotation", "[graph][manifold]") {
  std::mt19937_64 rng(106);
  for (const Case& c : allCases()) {
    if (c.quat_offsets.empty()) continue;
    const int nt = c.m->TangentSize();
    for (int i = 0; i < kPoints; ++i) {
      const Eigen::VectorXd x = c.point(rng);
      const Eigen::VectorXd y = plus(c, x, c.step(rng, 1.0));
      Eigen::VectorXd x_neg = x, y_neg = y;
      for (int o : c.quat_offsets) {
        x_neg.segment<4>(o) = -x.segment<4>(o);
        y_neg.segment<4>(o) = -y.segment<4>(o);
      }
      INFO(c.label << " point " << i);
      const Eigen::VectorXd d = minus(c, y, x);
      // Minus is blind to the sign of either argument.
      REQUIRE((minus(c, y_neg, x) - d).cwiseAbs().maxCoeff() < kExactTol);
      REQUIRE((minus(c, y, x_neg) - d).cwiseAbs().maxCoeff() < kExactTol);
      REQUIRE((minus(c, y_neg, x_neg) - d).cwiseAbs().maxCoeff() < kExactTol);
      // x and -x are at zero distance.
      REQUIRE(minus(c, x_neg, x).cwiseAbs().maxCoeff() < kExactTol);
      // Plus from -x gives the same rotation as Plus from x.
      REQUIRE((canonical(c, plus(c, x_neg, d)) - canonical(c, y)).cwiseAbs().maxCoeff() < kExactTol);
      // The Jacobians at -x still satisfy M P = I.
      REQUIRE((minusJacobian(c, x_neg) * plusJacobian(c, x_neg) - RowMat::Identity(nt, nt)).cwiseAbs().maxCoeff() <
              kExactTol);
    }
  }
}

TEST_CASE("Rotation Plus agrees with the so3 right perturbation q * Exp(d)", "[graph][manifold]") {
  std::mt19937_64 rng(107);
  const auto& m = raillomer::manifolds::rotation();
  for (int i = 0; i < kPoints; ++i) {
    const Eigen::Vector4d x = randomQuat(rng);
    const Eigen::Vector3d d = randomAngleStep(rng, kMaxAngle);
    Eigen::Vector4d y;
    m->Plus(x.data(), d.data(), y.data());
    const Eigen::Matrix3d R_expected =
        Eigen::Quaterniond(x[3], x[0], x[1], x[2]).toRotationMatrix() * raillomer::so3::exp<double>(d);
    const Eigen::Matrix3d R = Eigen::Quaterniond(y[3], y[0], y[1], y[2]).toRotationMatrix();
    REQUIRE((R - R_expected).cwiseAbs().maxCoeff() < kExactTol);
    REQUIRE(std::abs(y.norm() - 1.0) < 1e-12);  // Plus keeps the quaternion unit
  }
}

TEST_CASE("Line orthonormal representation round-trips Plücker coordinates", "[graph][manifold]") {
  std::mt19937_64 rng(108);
  std::normal_distribution<double> n(0.0, 5.0);
  const auto& m = raillomer::manifolds::line();
  for (int i = 0; i < kPoints; ++i) {
    const Eigen::Vector3d p(n(rng), n(rng), n(rng));
    const Eigen::Vector3d dir = (1.0 + std::abs(n(rng))) * randomUnit(rng);  // any length
    const Eigen::Vector3d mom = p.cross(dir);
    double line[5];
    raillomer::lineFromPlucker(mom, dir, line);
    Eigen::Vector3d m_out, d_out;
    raillomer::lineToPlucker(line, &m_out, &d_out);
    // Plücker coordinates are homogeneous; lineToPlucker returns them scaled to
    // |m|^2 + |d|^2 = 1, so scaling back by the input norm must give the input exactly.
    const double s = std::sqrt(mom.squaredNorm() + dir.squaredNorm());
    INFO("point " << i << " m " << mom.transpose() << " d " << dir.transpose());
    REQUIRE(std::abs(Eigen::Map<const Eigen::Vector4d>(line).norm() - 1.0) < 1e-12);
    REQUIRE((s * m_out - mom).norm() < 1e-9 * s);
    REQUIRE((s * d_out - dir).norm() < 1e-9 * s);

    // Every point the manifold reaches is a valid line (m . d = 0).
    Eigen::Vector4d delta;
    delta << randomAngleStep(rng, kMaxAngle), 0.5 * n(rng) / 5.0;
    double moved[5];
    m->Plus(line, delta.data(), moved);
    raillomer::lineToPlucker(moved, &m_out, &d_out);
    REQUIRE(std::abs(m_out.dot(d_out)) < 1e-12);
  }
}

TEST_CASE("Line through the origin has zero moment and keeps its direction", "[graph][manifold]") {
  std::mt19937_64 rng(109);
  for (int i = 0; i < kPoints; ++i) {
    const Eigen::Vector3d dir = 3.0 * randomUnit(rng);
    double line[5];
    raillomer::lineFromPlucker(Eigen::Vector3d::Zero(), dir, line);
    Eigen::Vector3d m_out, d_out;
    raillomer::lineToPlucker(line, &m_out, &d_out);
    INFO("direction " << dir.transpose() << " -> m " << m_out.transpose() << " d " << d_out.transpose());
    REQUIRE(std::isfinite(line[4]));
    REQUIRE(std::abs(Eigen::Map<const Eigen::Vector4d>(line).norm() - 1.0) < 1e-12);
    REQUIRE(m_out.norm() < 1e-12);
    REQUIRE((d_out - dir.normalized()).norm() < 1e-12);
    // The manifold still works there: the Jacobian pair and the inverse pair hold.
    const auto& m = raillomer::manifolds::line();
    RowMat P(5, 4), M(4, 5);
    m->PlusJacobian(line, P.data());
    m->MinusJacobian(line, M.data());
    REQUIRE((M * P - RowMat::Identity(4, 4)).cwiseAbs().maxCoeff() < kExactTol);
  }
}

TEST_CASE("Plane Plus keeps the normal unit and the offset additive", "[graph][manifold]") {
  std::mt19937_64 rng(110);
  const auto& m = raillomer::manifolds::plane();
  std::normal_distribution<double> n(0.0, 10.0);
  for (int i = 0; i < kPoints; ++i) {
    Eigen::Vector4d x;
    x << randomUnit(rng), n(rng);
    Eigen::Vector4d y = x;
    // A chain of large steps: unit length must not drift.
    for (int k = 0; k < 10; ++k) {
      std::uniform_real_distribution<double> u(-2.0, 2.0);
      const Eigen::Vector3d d(u(rng), u(rng), n(rng));
      Eigen::Vector4d next;
      m->Plus(y.data(), d.data(), next.data());
      REQUIRE(std::abs(next.head<3>().norm() - 1.0) < 1e-12);
      REQUIRE(std::abs(next[3] - (y[3] + d[2])) < 1e-12 * (1.0 + std::abs(y[3])));
      y = next;
    }
  }
}
