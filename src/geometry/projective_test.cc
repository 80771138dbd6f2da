#include "vggt_slam/geometry/projective.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// A rotation about a random axis by a random angle.
Eigen::Matrix3d RandomRotation(std::mt19937* rng) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const Eigen::Vector3d axis =
      Eigen::Vector3d(uniform(*rng), uniform(*rng), uniform(*rng)).normalized();
  return Eigen::AngleAxisd(M_PI * uniform(*rng), axis).toRotationMatrix();
}

// Focal lengths 200-1000 px, aspect 0.8-1.2, a little skew.
Eigen::Matrix3d RandomIntrinsics(std::mt19937* rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double focal = 200.0 + 800.0 * unit(*rng);
  Eigen::Matrix3d k;
  k << focal, 5.0 * (unit(*rng) - 0.5), 100.0 + 300.0 * unit(*rng), 0.0,
      focal * (0.8 + 0.4 * unit(*rng)), 100.0 + 200.0 * unit(*rng), 0.0, 0.0,
      1.0;
  return k;
}

TEST(RqDecomposition, FactorsRandomMatricesIntoUpperTimesOrthogonal) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> uniform(-3.0, 3.0);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Matrix3d m;
    for (int i = 0; i < 9; ++i) m.data()[i] = uniform(rng);
    if (std::abs(m.determinant()) < 1e-3) continue;
    Eigen::Matrix3d upper;
    Eigen::Matrix3d rotation;
    RqDecomposition(m, &upper, &rotation, "random");
    EXPECT_LT((upper * rotation - m).norm(), 1e-12 * m.norm());
    EXPECT_EQ(upper(1, 0), 0.0);
    EXPECT_EQ(upper(2, 0), 0.0);
    EXPECT_EQ(upper(2, 1), 0.0);
    for (int i = 0; i < 3; ++i) EXPECT_GT(upper(i, i), 0.0);
    EXPECT_LT(
        (rotation * rotation.transpose() - Eigen::Matrix3d::Identity()).norm(),
        1e-12);
    EXPECT_NEAR(
        rotation.determinant(), m.determinant() > 0 ? 1.0 : -1.0, 1e-12);
  }
}

TEST(DecomposeProjection, RecoversRandomCamerasUpToTheProjectiveScale) {
  std::mt19937 rng(32);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Matrix3d k = RandomIntrinsics(&rng);
    const Eigen::Matrix3d r = RandomRotation(&rng);
    const Eigen::Vector3d t(
        5 * uniform(rng), 5 * uniform(rng), 5 * uniform(rng));
    // Any non-zero scale, negative ones included.
    const double lambda =
        (trial % 2 == 0 ? 1.0 : -1.0) * (0.01 + 10 * (uniform(rng) + 1));
    Matrix34d p;
    p.leftCols<3>() = k * r;
    p.col(3) = k * t;
    const ProjectiveCamera camera = DecomposeProjection(lambda * p, "camera");
    EXPECT_LT((camera.intrinsics - k).norm(), 1e-9 * k.norm()) << trial;
    EXPECT_EQ(camera.intrinsics(2, 2), 1.0);
    EXPECT_NEAR(camera.cam_from_world.linear().determinant(), 1.0, 1e-12);
    EXPECT_LT((camera.cam_from_world.linear() - r).norm(), 1e-10);
    EXPECT_LT((camera.cam_from_world.translation() - t).norm(), 1e-9);
  }
}

TEST(DecomposeProjection, RejectsSingularProjections) {
  Matrix34d p = Matrix34d::Zero();
  p(0, 0) = 1.0;
  p(1, 1) = 1.0;
  try {
    DecomposeProjection(p, "node 3 (submap 0, frame 3)");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("node 3 (submap 0, frame 3)"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace vggt_slam
