#include "vggt_slam/backend/sl4.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <random>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

constexpr Sl4Basis kBases[] = {Sl4Basis::kOrthonormal, Sl4Basis::kLegacy};

Vector15d RandomTangent(std::mt19937* rng, double magnitude) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Vector15d xi;
  for (int i = 0; i < 15; ++i) xi[i] = normal(*rng);
  return magnitude * xi / xi.norm();
}

Eigen::Matrix4d Unit(int row, int col) {
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Zero();
  matrix(row, col) = 1.0;
  return matrix;
}

// exp by its Taylor series with many terms: an independent reference for
// Eigen's scaling-and-squaring at small norms.
Eigen::Matrix4d SeriesExp(const Eigen::Matrix4d& a) {
  Eigen::Matrix4d sum = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d term = Eigen::Matrix4d::Identity();
  for (int k = 1; k < 40; ++k) {
    term = term * a / static_cast<double>(k);
    sum += term;
  }
  return sum;
}

TEST(Sl4Basis, OrthonormalGeneratorsAreThoseOfMethodMd) {
  const double r2 = std::sqrt(2.0);
  const Sl4Basis basis = Sl4Basis::kOrthonormal;
  const int pairs[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
  for (int k = 0; k < 6; ++k) {
    const int i = pairs[k][0];
    const int j = pairs[k][1];
    EXPECT_TRUE(Sl4Hat(Vector15d::Unit(k), basis)
                    .isApprox((Unit(i, j) - Unit(j, i)) / r2, 1e-15));
    EXPECT_TRUE(Sl4Hat(Vector15d::Unit(6 + k), basis)
                    .isApprox((Unit(i, j) + Unit(j, i)) / r2, 1e-15));
  }
  EXPECT_TRUE(
      Sl4Hat(Vector15d::Unit(12), basis)
          .isApprox(Eigen::Vector4d(1, -1, 0, 0).asDiagonal().toDenseMatrix() /
                    r2));
  EXPECT_TRUE(
      Sl4Hat(Vector15d::Unit(13), basis)
          .isApprox(Eigen::Vector4d(1, 1, -2, 0).asDiagonal().toDenseMatrix() /
                    std::sqrt(6.0)));
  EXPECT_TRUE(
      Sl4Hat(Vector15d::Unit(14), basis)
          .isApprox(Eigen::Vector4d(1, 1, 1, -3).asDiagonal().toDenseMatrix() /
                    std::sqrt(12.0)));
  // Orthonormal under the Frobenius product.
  const Eigen::Matrix<double, 16, 15>& hat = Sl4HatMatrix(basis);
  EXPECT_LT((hat.transpose() * hat - Eigen::Matrix<double, 15, 15>::Identity())
                .norm(),
            1e-14);
}

TEST(Sl4Basis, LegacyGeneratorsAreThoseOfPre2026Gtsam) {
  const Sl4Basis basis = Sl4Basis::kLegacy;
  int k = 0;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      if (i == j) continue;
      EXPECT_EQ(Sl4Hat(Vector15d::Unit(k++), basis), Unit(i, j)) << i << j;
    }
  }
  EXPECT_EQ(Sl4Hat(Vector15d::Unit(12), basis),
            Eigen::Vector4d(1, -1, 0, 0).asDiagonal().toDenseMatrix());
  EXPECT_EQ(Sl4Hat(Vector15d::Unit(13), basis),
            Eigen::Vector4d(0, 1, -1, 0).asDiagonal().toDenseMatrix());
  EXPECT_EQ(Sl4Hat(Vector15d::Unit(14), basis),
            Eigen::Vector4d(0, 0, 1, -1).asDiagonal().toDenseMatrix());
  // The legacy reading of a diagonal with a trace: A00, A00 + A11, -A33.
  const Vector15d coordinates =
      Sl4Vee(Eigen::Vector4d(2, 3, 5, 7).asDiagonal().toDenseMatrix(), basis);
  EXPECT_EQ(coordinates.head<12>(), (Eigen::Matrix<double, 12, 1>::Zero()));
  EXPECT_EQ(coordinates[12], 2.0);
  EXPECT_EQ(coordinates[13], 5.0);
  EXPECT_EQ(coordinates[14], -7.0);
}

TEST(Sl4, OrthonormalVeeDropsTheTraceOnly) {
  // Vee(A + c I) = Vee(A): the identity is orthogonal to sl(4).
  std::mt19937 rng(3);
  const Vector15d xi = RandomTangent(&rng, 0.7);
  const Eigen::Matrix4d a = Sl4Hat(xi) + 2.5 * Eigen::Matrix4d::Identity();
  EXPECT_LT((Sl4Vee(a) - xi).norm(), 1e-14);
}

TEST(Sl4, HatAndVeeAreInverse) {
  std::mt19937 rng(1);
  for (Sl4Basis basis : kBases) {
    for (int trial = 0; trial < 50; ++trial) {
      const Vector15d xi = RandomTangent(&rng, 3.0);
      const Eigen::Matrix4d a = Sl4Hat(xi, basis);
      EXPECT_NEAR(a.trace(), 0.0, 1e-14);
      EXPECT_LT((Sl4Vee(a, basis) - xi).norm(), 1e-14);
      // And Hat(Vee(A)) = A on traceless matrices.
      Eigen::Matrix4d traceless = Eigen::Matrix4d::Random();
      traceless -= traceless.trace() / 4.0 * Eigen::Matrix4d::Identity();
      EXPECT_LT((Sl4Hat(Sl4Vee(traceless, basis), basis) - traceless).norm(),
                1e-14);
    }
  }
}

TEST(Sl4, ExpMatchesSeriesAndLogInvertsIt) {
  std::mt19937 rng(2);
  for (Sl4Basis basis : kBases) {
    for (int trial = 0; trial < 30; ++trial) {
      const Vector15d xi = RandomTangent(&rng, 0.05 + 0.05 * trial);
      const Eigen::Matrix4d h = Sl4Exp(xi, basis);
      EXPECT_NEAR(h.determinant(), 1.0, 1e-13);
      EXPECT_LT((h - SeriesExp(Sl4Hat(xi, basis))).norm(), 1e-12);
      EXPECT_LT((Sl4Log(h, basis) - xi).norm(), 1e-10) << trial;
      EXPECT_LT((Sl4Exp(Sl4Log(h, basis), basis) - h).norm(), 1e-10);
    }
  }
}

TEST(Sl4, LogRefusesMatricesWithoutAPrincipalLogarithm) {
  const Eigen::Matrix4d flip =
      Eigen::Vector4d(-1, -1, 1, 1).asDiagonal().toDenseMatrix();
  ASSERT_NEAR(flip.determinant(), 1.0, 0.0);
  try {
    Sl4Log(flip, Sl4Basis::kOrthonormal, "node 7");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("node 7"), std::string::npos);
  }
}

TEST(Sl4, NormalizeGivesUnitDeterminantAndNamesTheFrameOnFailure) {
  Eigen::Matrix4d m =
      Eigen::Matrix4d::Random() + 4.0 * Eigen::Matrix4d::Identity();
  ASSERT_GT(m.determinant(), 0.0);
  const Eigen::Matrix4d h = NormalizeSl4(3.0 * m, "x");
  EXPECT_NEAR(h.determinant(), 1.0, 1e-14);
  EXPECT_LT((h - NormalizeSl4(m, "x")).norm(), 1e-14);

  Eigen::Matrix4d reflection = Eigen::Matrix4d::Identity();
  reflection(0, 0) = -1.0;
  for (const Eigen::Matrix4d& bad :
       {reflection,
        Eigen::Matrix4d::Zero().eval(),
        Eigen::Matrix4d::Constant(std::numeric_limits<double>::quiet_NaN())
            .eval()}) {
    try {
      NormalizeSl4(bad, "submap 4, frame 2");
      FAIL() << "expected InputError";
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find("submap 4, frame 2"),
                std::string::npos)
          << error.what();
    }
    Eigen::Matrix4d unused;
    EXPECT_FALSE(TryNormalizeSl4(bad, &unused));
  }
}

TEST(Sl4, RetractAndLocalCoordinatesAreInverse) {
  std::mt19937 rng(4);
  for (Sl4Basis basis : kBases) {
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Matrix4d h_a = Sl4Exp(RandomTangent(&rng, 1.0), basis);
      const Vector15d xi = RandomTangent(&rng, 0.02 + 0.01 * trial);
      const Eigen::Matrix4d step =
          Eigen::Matrix4d::Identity() + Sl4Hat(xi, basis);
      ASSERT_GT(step.determinant(), 0.0);
      const Eigen::Matrix4d h_b = Sl4Retract(h_a, xi, basis);
      EXPECT_NEAR(h_b.determinant(), 1.0, 1e-12);
      // The first-order formula, written out.
      EXPECT_LT((h_b - h_a * step / std::pow(step.determinant(), 0.25)).norm(),
                1e-12);
      EXPECT_LT((Sl4LocalCoordinates(h_a, h_b, basis) - xi).norm(), 1e-11);
      // Retract(H_a, Local(H_a, H_c)) = H_c for H_c near H_a.
      const Eigen::Matrix4d h_c = h_a * Sl4Exp(RandomTangent(&rng, 0.3), basis);
      EXPECT_LT(
          (Sl4Retract(h_a, Sl4LocalCoordinates(h_a, h_c, basis), basis) - h_c)
              .norm(),
          1e-11);
    }
  }
}

TEST(Sl4, RetractFallsBackToExpAndStaysFinite) {
  std::mt19937 rng(5);
  const Eigen::Matrix4d h = Sl4Exp(RandomTangent(&rng, 0.5));
  // I + xi^ = diag(-1, 5/3, 5/3, 5/3): det < 0, so the exponential is used.
  const Vector15d xi =
      Sl4Vee(Eigen::Vector4d(-2, 2.0 / 3, 2.0 / 3, 2.0 / 3).asDiagonal());
  const Eigen::Matrix4d retracted = Sl4Retract(h, xi);
  EXPECT_LT((retracted - h * Sl4Exp(xi)).norm(), 1e-12);
  EXPECT_NEAR(retracted.determinant(), 1.0, 1e-12);
  // Absurd or invalid steps leave H unchanged instead of failing.
  EXPECT_TRUE(Sl4Retract(h, Vector15d::Constant(1e300)).allFinite());
  EXPECT_EQ(
      Sl4Retract(h,
                 Vector15d::Constant(std::numeric_limits<double>::quiet_NaN())),
      h);
}

TEST(Sl4, SimilarityRoundTrip) {
  Sim3d similarity;
  similarity.scale = 2.5;
  similarity.rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  similarity.translation = Eigen::Vector3d(1, -2, 0.5);
  const Eigen::Matrix4d h = Sl4FromSim3(similarity, "test");
  EXPECT_NEAR(h.determinant(), 1.0, 1e-14);
  const Sim3d back = Sim3FromSl4(h, "test");
  EXPECT_NEAR(back.scale, similarity.scale, 1e-12);
  EXPECT_LT((back.rotation - similarity.rotation).norm(), 1e-12);
  EXPECT_LT((back.translation - similarity.translation).norm(), 1e-12);
  // The SL(4) point maps points like the similarity (after de-homogenising).
  const Eigen::Vector3d point(0.3, -1.0, 4.0);
  EXPECT_LT(
      ((h * point.homogeneous()).hnormalized() - similarity * point).norm(),
      1e-12);
  Rigid3d rigid = Rigid3d::Identity();
  rigid.linear() = similarity.rotation;
  rigid.translation() = similarity.translation;
  EXPECT_EQ(Sl4FromRigid(rigid), rigid.matrix());
  similarity.scale = -1.0;
  EXPECT_THROW(Sl4FromSim3(similarity, "test"), InputError);
}

TEST(Sl4, ParsesBasisNames) {
  EXPECT_EQ(ParseSl4Basis("legacy", "--basis"), Sl4Basis::kLegacy);
  EXPECT_EQ(ParseSl4Basis("orthonormal", "--basis"), Sl4Basis::kOrthonormal);
  EXPECT_THROW(ParseSl4Basis("gtsam", "--basis"), InputError);
}

}  // namespace
}  // namespace vggt_slam
