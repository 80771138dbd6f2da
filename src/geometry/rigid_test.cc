#include "vggt_slam/geometry/rigid.h"

#include <gtest/gtest.h>

#include <random>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

Eigen::Matrix3Xd RandomPoints(int count, std::mt19937* rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Matrix3Xd points(3, count);
  for (int i = 0; i < count; ++i) {
    points.col(i) << normal(*rng), normal(*rng), normal(*rng);
  }
  return points;
}

TEST(EstimateSimilarity, RecoversAKnownSimilarity) {
  std::mt19937 rng(7);
  const Eigen::Matrix3Xd source = RandomPoints(50, &rng);
  Sim3d truth;
  truth.scale = 2.5;
  truth.rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  truth.translation = Eigen::Vector3d(1, -2, 0.5);
  Eigen::Matrix3Xd target(3, source.cols());
  for (int i = 0; i < source.cols(); ++i) target.col(i) = truth * source.col(i);

  const Sim3d estimate = EstimateSimilarity(source, target, true);
  EXPECT_NEAR(estimate.scale, 2.5, 1e-12);
  EXPECT_LT((estimate.rotation - truth.rotation).norm(), 1e-12);
  EXPECT_LT((estimate.translation - truth.translation).norm(), 1e-12);

  const Sim3d rigid = EstimateSimilarity(source, target, false);
  EXPECT_DOUBLE_EQ(rigid.scale, 1.0);
  EXPECT_NEAR(rigid.rotation.determinant(), 1.0, 1e-12);
}

TEST(EstimateSimilarity, FixesReflections) {
  std::mt19937 rng(3);
  const Eigen::Matrix3Xd source = RandomPoints(20, &rng);
  Eigen::Matrix3Xd mirrored = source;
  mirrored.row(2) *= -1.0;
  const Sim3d estimate = EstimateSimilarity(source, mirrored, true);
  EXPECT_NEAR(estimate.rotation.determinant(), 1.0, 1e-12);
}

TEST(EstimateSimilarity, RefusesCollinearPoints) {
  Eigen::Matrix3Xd line(3, 10);
  for (int i = 0; i < 10; ++i) line.col(i) = Eigen::Vector3d(i, 2.0 * i, 0.5 * i);
  try {
    EstimateSimilarity(line, line, true, "Sim(3) alignment");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("degenerate"), std::string::npos);
  }
}

TEST(EstimateSimilarity, RefusesTooFewPoints) {
  const Eigen::Matrix3Xd two = Eigen::Matrix3Xd::Random(3, 2);
  EXPECT_THROW(EstimateSimilarity(two, two, true), InputError);
}

TEST(Sim3d, InverseAndPoseTransform) {
  Sim3d transform;
  transform.scale = 0.5;
  transform.rotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).matrix();
  transform.translation = Eigen::Vector3d(1, 2, 3);
  const Eigen::Vector3d point(0.3, -0.2, 4.0);
  EXPECT_LT((transform.Inverse() * (transform * point) - point).norm(), 1e-12);
  Rigid3d pose = Rigid3d::Identity();
  pose.translation() = point;
  const Rigid3d moved = transform.TransformPose(pose);
  EXPECT_LT((moved.translation() - transform * point).norm(), 1e-12);
  EXPECT_LT((moved.linear() - transform.rotation).norm(), 1e-12);
}

TEST(Quaternion, RoundTripsWithPositiveW) {
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(2.5, Eigen::Vector3d(0.2, -1, 0.4).normalized()).matrix();
  const Eigen::Vector4d q = QuaternionXyzwFromRotation(rotation);
  EXPECT_GE(q[3], 0.0);
  EXPECT_LT((RotationFromQuaternionXyzw(q) - rotation).norm(), 1e-12);
}

}  // namespace
}  // namespace vggt_slam
