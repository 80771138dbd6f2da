#include "sl4_factor.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/manifold_test_utils.h>
#include <ceres/numeric_diff_cost_function.h>
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <iostream>
#include <limits>
#include <memory>
#include <random>

namespace vggt_slam {
namespace {

using ceres::Vector;
using Jacobian = Eigen::Matrix<double, 15, 16, Eigen::RowMajor>;

constexpr Sl4Basis kBases[] = {Sl4Basis::kOrthonormal, Sl4Basis::kLegacy};

Vector15d RandomTangent(std::mt19937* rng, double magnitude) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Vector15d xi;
  for (int i = 0; i < 15; ++i) xi[i] = normal(*rng);
  return magnitude * xi / xi.norm();
}

Vector Flatten(const Eigen::Matrix4d& matrix) {
  const Matrix4dRowMajor row_major = matrix;
  return Eigen::Map<const Eigen::Matrix<double, 16, 1>>(row_major.data());
}

// An SL(4) element with singular values c, 1, 1, 1/c: far from a
// similarity, as drifted VGGT-SLAM 1.0 nodes get (condition number c^2).
Eigen::Matrix4d IllConditioned(std::mt19937* rng, double c = 1e2) {
  const Eigen::Matrix4d u =
      Sl4Exp(RandomTangent(rng, 1.0)).householderQr().householderQ();
  const Eigen::Matrix4d v =
      Sl4Exp(RandomTangent(rng, 1.0)).householderQr().householderQ();
  Eigen::Matrix4d m =
      u * Eigen::Vector4d(c, 1.0, 1.0, 1.0 / c).asDiagonal() * v.transpose();
  if (m.determinant() < 0) m.row(0) *= -1.0;
  return NormalizeSl4(m, "test");
}

TEST(Sl4Manifold, CeresInvariantsHold) {
  using namespace ceres;  // the invariant macro names Ceres' matchers
                          // unqualified
  std::mt19937 rng(11);
  for (Sl4Basis basis : kBases) {
    const Sl4Manifold manifold(basis);
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::Matrix4d h = trial < 7
                                    ? Sl4Exp(RandomTangent(&rng, 1.5), basis)
                                    : IllConditioned(&rng);
      const Vector x = Flatten(h);
      const Vector delta = RandomTangent(&rng, 0.1);
      const Vector y = Flatten(h * Sl4Exp(RandomTangent(&rng, 0.2), basis));
      EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, 1e-8);
    }
  }
}

TEST(Sl4Manifold, PlusAlwaysReturnsAFinitePoint) {
  const Sl4Manifold manifold(Sl4Basis::kOrthonormal);
  const Vector x = Flatten(Eigen::Matrix4d::Identity());
  for (double value : {1e300,
                       -1e300,
                       std::numeric_limits<double>::quiet_NaN(),
                       std::numeric_limits<double>::infinity(),
                       50.0}) {
    const Vector delta = Vector::Constant(15, value);
    Vector result(16);
    EXPECT_TRUE(manifold.Plus(x.data(), delta.data(), result.data()));
    EXPECT_TRUE(result.allFinite()) << value;
  }
}

// Residual-only evaluation of the analytic factor, for numeric diff.
struct ResidualOnly {
  explicit ResidualOnly(const Sl4BetweenCost* cost) : cost(cost) {}
  bool operator()(const double* a, const double* b, double* residual) const {
    const double* parameters[2] = {a, b};
    return cost->Evaluate(parameters, residual, nullptr);
  }
  const Sl4BetweenCost* cost;
};

// The factor as a function of tangent steps at (H_a, H_b): what the
// optimiser differentiates, and well scaled even where H is ill-conditioned.
struct ResidualOfSteps {
  ResidualOfSteps(const Sl4BetweenCost* cost,
                  const Eigen::Matrix4d& h_a,
                  const Eigen::Matrix4d& h_b,
                  Sl4Basis basis)
      : cost(cost), h_a(h_a), h_b(h_b), basis(basis) {}
  bool operator()(const double* step_a,
                  const double* step_b,
                  double* residual) const {
    const Vector a =
        Flatten(Sl4Retract(h_a, Eigen::Map<const Vector15d>(step_a), basis));
    const Vector b =
        Flatten(Sl4Retract(h_b, Eigen::Map<const Vector15d>(step_b), basis));
    const double* parameters[2] = {a.data(), b.data()};
    return cost->Evaluate(parameters, residual, nullptr);
  }
  const Sl4BetweenCost* cost;
  Eigen::Matrix4d h_a;
  Eigen::Matrix4d h_b;
  Sl4Basis basis;
};

struct JacobianErrors {
  double ambient = 0.0;   // 15x16 blocks vs Ridders on the 16 entries
  double tangent = 0.0;   // 15x15 (times PlusJacobian) vs Ridders on steps
  double autodiff = 0.0;  // 15x16 blocks vs ceres::AutoDiffCostFunction
};

template <typename Matrix>
double RelativeError(const Matrix& actual, const Matrix& expected) {
  return (actual - expected).norm() / std::max(expected.norm(), 1e-300);
}

// Relative Frobenius errors of the analytic Jacobians. `ambient_step` is
// Ridders' initial step relative to each matrix entry; 0 skips that check.
JacobianErrors CompareJacobians(const Eigen::Matrix4d& h_a,
                                const Eigen::Matrix4d& h_b,
                                const Eigen::Matrix4d& measured,
                                Sl4Basis basis,
                                BetweenChart chart,
                                double ambient_step) {
  const double sigma = 0.05;
  const Sl4BetweenCost analytic(measured, sigma, basis, chart);
  const Vector a = Flatten(h_a);
  const Vector b = Flatten(h_b);
  const double* parameters[2] = {a.data(), b.data()};
  Jacobian analytic_a, analytic_b;
  Vector15d r_analytic;
  double* analytic_jacobians[2] = {analytic_a.data(), analytic_b.data()};
  EXPECT_TRUE(
      analytic.Evaluate(parameters, r_analytic.data(), analytic_jacobians));
  JacobianErrors errors;

  if (ambient_step > 0.0) {
    ceres::NumericDiffOptions options;
    options.ridders_relative_initial_step_size = ambient_step;
    ceres::NumericDiffCostFunction<ResidualOnly, ceres::RIDDERS, 15, 16, 16>
        numeric(
            new ResidualOnly(&analytic), ceres::TAKE_OWNERSHIP, 15, options);
    Jacobian numeric_a, numeric_b;
    Vector15d residual;
    double* jacobians[2] = {numeric_a.data(), numeric_b.data()};
    EXPECT_TRUE(numeric.Evaluate(parameters, residual.data(), jacobians));
    errors.ambient = std::max(RelativeError(analytic_a, numeric_a),
                              RelativeError(analytic_b, numeric_b));
  }

  {
    ceres::NumericDiffOptions options;
    options.ridders_relative_initial_step_size = 1e-4;  // absolute at 0
    ceres::NumericDiffCostFunction<ResidualOfSteps, ceres::RIDDERS, 15, 15, 15>
        numeric(new ResidualOfSteps(&analytic, h_a, h_b, basis),
                ceres::TAKE_OWNERSHIP,
                15,
                options);
    const Vector15d zero = Vector15d::Zero();
    const double* steps[2] = {zero.data(), zero.data()};
    using TangentJacobian = Eigen::Matrix<double, 15, 15, Eigen::RowMajor>;
    TangentJacobian numeric_a, numeric_b;
    Vector15d residual;
    double* jacobians[2] = {numeric_a.data(), numeric_b.data()};
    EXPECT_TRUE(numeric.Evaluate(steps, residual.data(), jacobians));
    const Sl4Manifold manifold(basis);
    Eigen::Matrix<double, 16, 15, Eigen::RowMajor> plus_a, plus_b;
    manifold.PlusJacobian(a.data(), plus_a.data());
    manifold.PlusJacobian(b.data(), plus_b.data());
    errors.tangent = std::max(
        RelativeError(TangentJacobian(analytic_a * plus_a), numeric_a),
        RelativeError(TangentJacobian(analytic_b * plus_b), numeric_b));
  }

  if (chart == BetweenChart::kFirstOrder) {
    ceres::AutoDiffCostFunction<Sl4BetweenFunctor, 15, 16, 16> autodiff(
        new Sl4BetweenFunctor(measured, sigma, basis));
    Jacobian auto_a, auto_b;
    Vector15d r_auto;
    double* jacobians[2] = {auto_a.data(), auto_b.data()};
    EXPECT_TRUE(autodiff.Evaluate(parameters, r_auto.data(), jacobians));
    // Round-off grows with the conditioning of the matrices multiplied.
    const double magnitude =
        measured.inverse().norm() * h_a.inverse().norm() * h_b.norm();
    EXPECT_LT((r_auto - r_analytic).norm(), 1e-13 * magnitude / sigma);
    errors.autodiff = std::max(RelativeError(analytic_a, auto_a),
                               RelativeError(analytic_b, auto_b));
  }
  return errors;
}

TEST(Sl4BetweenCost, AnalyticJacobiansMatchNumericAndAutodiff) {
  std::mt19937 rng(12);
  for (Sl4Basis basis : kBases) {
    for (BetweenChart chart : {BetweenChart::kFirstOrder, BetweenChart::kLog}) {
      JacobianErrors random;
      JacobianErrors ill;
      for (int trial = 0; trial < 20; ++trial) {
        const bool ill_conditioned = trial >= 10;
        const Eigen::Matrix4d h_a =
            ill_conditioned ? IllConditioned(&rng)
                            : Sl4Exp(RandomTangent(&rng, 1.0), basis);
        // The measurement conjugates the tangent step (R = Z^-1 (I + d^)^-1
        // Z ...), amplifying it by cond(Z): keep that moderate so that finite
        // differences stay in the linear range.
        const Eigen::Matrix4d measured =
            ill_conditioned ? IllConditioned(&rng, 3.0)
                            : Sl4Exp(RandomTangent(&rng, 1.0), basis);
        // H_b near H_a Z, where the factor works (a loop with drift).
        const Eigen::Matrix4d h_b =
            h_a * measured * Sl4Exp(RandomTangent(&rng, 0.3), basis);
        // At ill-conditioned points entry-wise steps must stay below the
        // smallest singular value (1e-2) for H^-1 to look linear; the log
        // chart is then too curved for entry-wise Ridders at any step, so it
        // is checked in tangent coordinates only.
        const double ambient_step =
            !ill_conditioned
                ? 1e-3
                : (chart == BetweenChart::kFirstOrder ? 1e-5 : 0.0);
        const JacobianErrors errors =
            CompareJacobians(h_a, h_b, measured, basis, chart, ambient_step);
        JacobianErrors& worst = ill_conditioned ? ill : random;
        worst.ambient = std::max(worst.ambient, errors.ambient);
        worst.tangent = std::max(worst.tangent, errors.tangent);
        worst.autodiff = std::max(worst.autodiff, errors.autodiff);
      }
      std::cout << "[jacobian check] basis " << Sl4BasisName(basis)
                << ", chart " << BetweenChartName(chart)
                << ": max relative error, random / ill-conditioned points: "
                   "ambient vs numeric "
                << random.ambient << " / " << ill.ambient
                << ", tangent vs numeric " << random.tangent << " / "
                << ill.tangent << ", vs autodiff " << random.autodiff << " / "
                << ill.autodiff << "\n";
      EXPECT_LT(random.ambient, 1e-8);
      EXPECT_LT(ill.ambient, 1e-7);
      EXPECT_LT(random.tangent, 1e-8);
      EXPECT_LT(ill.tangent, 1e-7);
      EXPECT_LT(random.autodiff, 1e-10);
      EXPECT_LT(ill.autodiff, 1e-10);
    }
  }
}

TEST(Sl4BetweenCost, ResidualIsTheWhitenedChartError) {
  std::mt19937 rng(13);
  const Eigen::Matrix4d h_a = Sl4Exp(RandomTangent(&rng, 1.0));
  const Eigen::Matrix4d measured = Sl4Exp(RandomTangent(&rng, 1.0));
  const Eigen::Matrix4d h_b = h_a * measured * Sl4Exp(RandomTangent(&rng, 0.2));
  const Vector a = Flatten(h_a);
  const Vector b = Flatten(h_b);
  const double* parameters[2] = {a.data(), b.data()};
  const Eigen::Matrix4d relative = measured.inverse() * h_a.inverse() * h_b;
  for (BetweenChart chart : {BetweenChart::kFirstOrder, BetweenChart::kLog}) {
    Sl4BetweenCost cost(measured, 0.05, Sl4Basis::kOrthonormal, chart);
    Vector15d residual;
    ASSERT_TRUE(cost.Evaluate(parameters, residual.data(), nullptr));
    const Vector15d expected =
        chart == BetweenChart::kFirstOrder
            ? Vector15d(Sl4Vee(relative - Eigen::Matrix4d::Identity()) / 0.05)
            : Vector15d(Sl4Log(relative) / 0.05);
    EXPECT_LT((residual - expected).norm(), 1e-10);
  }
  // Zero at H_b = H_a Z.
  const Vector b_exact = Flatten(h_a * measured);
  const double* exact[2] = {a.data(), b_exact.data()};
  Sl4BetweenCost cost(
      measured, 0.05, Sl4Basis::kOrthonormal, BetweenChart::kFirstOrder);
  Vector15d residual;
  ASSERT_TRUE(cost.Evaluate(exact, residual.data(), nullptr));
  EXPECT_LT(residual.norm(), 1e-12);
}

}  // namespace
}  // namespace vggt_slam
