#include "vggt_slam/eval/metrics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vggt_slam {
namespace {

TEST(ComputeErrorStatistics, MatchesHandComputedValues) {
  // errors 1, 2, 3, 6: sum 12, squares 1 + 4 + 9 + 36 = 50.
  const ErrorStatistics even = ComputeErrorStatistics({3.0, 1.0, 6.0, 2.0});
  EXPECT_EQ(even.count, 4u);
  EXPECT_DOUBLE_EQ(even.mean, 3.0);
  EXPECT_DOUBLE_EQ(even.median, 2.5);  // mean of the two middle values
  EXPECT_DOUBLE_EQ(even.sse, 50.0);
  EXPECT_DOUBLE_EQ(even.rmse, std::sqrt(12.5));
  // Population std: deviations -2 -1 0 3, squares 4 1 0 9 -> 14 / 4.
  EXPECT_DOUBLE_EQ(even.std, std::sqrt(3.5));
  EXPECT_EQ(even.min, 1.0);
  EXPECT_EQ(even.max, 6.0);
  const ErrorStatistics odd = ComputeErrorStatistics({5.0, 1.0, 2.0});
  EXPECT_EQ(odd.median, 2.0);
}

TEST(RpePairsByFrames, UsesConsecutiveNonOverlappingPairs) {
  using Pairs = IndexPairs;
  EXPECT_EQ(RpePairsByFrames(10, 3), (Pairs{{0, 3}, {3, 6}, {6, 9}}));
  EXPECT_EQ(RpePairsByFrames(9, 3), (Pairs{{0, 3}, {3, 6}}));
  EXPECT_EQ(RpePairsByFrames(4, 1), (Pairs{{0, 1}, {1, 2}, {2, 3}}));
  EXPECT_TRUE(RpePairsByFrames(3, 5).empty());
}

TEST(RpePairsByPathLength, RestartsTheSumAtEveryKeptPose) {
  // Steps of 1 m along x: the path reaches 2.5 m at pose 3, then 3 more
  // steps (the sum restarts at pose 3) reach it again at 6, then at 9.
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < 11; ++i) positions.emplace_back(i, 0.0, 0.0);
  EXPECT_EQ(RpePairsByPathLength(positions, 2.5), (IndexPairs{{3, 6}, {6, 9}}));
  // Exactly reaching delta counts (>=).
  EXPECT_EQ(RpePairsByPathLength(positions, 2.0),
            (IndexPairs{{2, 4}, {4, 6}, {6, 8}, {8, 10}}));
  EXPECT_TRUE(RpePairsByPathLength(positions, 20.0).empty());
}

Rigid3d Pose(const Eigen::Vector3d& axis,
             double angle_rad,
             const Eigen::Vector3d& t) {
  Rigid3d pose = Rigid3d::Identity();
  pose.linear() =
      Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  pose.translation() = t;
  return pose;
}

TEST(ComputeRelativePoseErrors, RecoversAKnownRelativePerturbation) {
  const std::vector<Rigid3d> groundtruth = {Pose({0, 0, 1}, 0.3, {1, 2, 3}),
                                            Pose({1, 1, 0}, -0.7, {2, 0, -1}),
                                            Pose({0, 1, 0}, 1.1, {0, 0, 0})};
  // Estimate j = estimate i * (true relative motion) * D with a known D:
  // then E = D exactly.
  const Rigid3d perturbation =
      Pose({1, 0, 0}, 5.0 * M_PI / 180.0, {0.3, 0.0, 0.4});
  // A common rigid change of world frame must not change the RPE.
  const Rigid3d world_change = Pose({1, 2, 3}, 2.0, {10, -5, 7});
  std::vector<Rigid3d> estimate = {world_change * groundtruth[0]};
  estimate.push_back(estimate[0] * (groundtruth[0].inverse() * groundtruth[1]) *
                     perturbation);
  estimate.push_back(estimate[1] * (groundtruth[1].inverse() * groundtruth[2]));
  const RelativePoseErrors errors =
      ComputeRelativePoseErrors(groundtruth, estimate, {{0, 1}, {1, 2}});
  ASSERT_EQ(errors.translation_m.size(), 2u);
  EXPECT_NEAR(errors.translation_m[0], 0.5, 1e-12);
  EXPECT_NEAR(errors.rotation_deg[0], 5.0, 1e-10);
  EXPECT_NEAR(errors.translation_m[1], 0.0, 1e-12);
  EXPECT_NEAR(errors.rotation_deg[1], 0.0, 1e-6);
}

}  // namespace
}  // namespace vggt_slam
