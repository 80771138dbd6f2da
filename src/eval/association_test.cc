#include "vggt_slam/eval/association.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "vggt_slam/io/trajectory.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {

using Indices = std::vector<size_t>;

TEST(AssociateLikeEvo, ShorterEstimateDrivesAndReusesGroundTruthPoses) {
  // Stamps are multiples of 1/8 so that every difference is exact.
  const std::vector<double> groundtruth = {0.0, 1.0, 2.0, 3.0, 4.0};
  const std::vector<double> estimate = {1.125, 1.25, 2.875};
  const Association association =
      AssociateLikeEvo(groundtruth, estimate, 0.25, 0.0);
  // Both 1.125 and 1.25 take ground-truth pose 1: not one-to-one.
  EXPECT_EQ(association.estimate_indices, (Indices{0, 1, 2}));
  EXPECT_EQ(association.groundtruth_indices, (Indices{1, 1, 3}));
  // 1.25 is exactly max_time_diff from 1.0: the bound is inclusive.
}

TEST(AssociateLikeEvo, KeepsPairsAtExactlyMaxDiffAndDropsBeyond) {
  const std::vector<double> groundtruth = {0.0, 1.0, 2.0, 3.0};
  const std::vector<double> estimate = {0.5, 2.625};
  // 0.5 is 0.5 from both 0 and 1: inclusive bound, first index on the tie.
  const Association association =
      AssociateLikeEvo(groundtruth, estimate, 0.5, 0.0);
  EXPECT_EQ(association.estimate_indices, (Indices{0, 1}));
  EXPECT_EQ(association.groundtruth_indices, (Indices{0, 3}));
  const Association tighter =
      AssociateLikeEvo(groundtruth, estimate, 0.375, 0.0);
  EXPECT_EQ(tighter.estimate_indices, (Indices{1}));
}

TEST(AssociateLikeEvo, ShorterGroundTruthDrivesWhenTheEstimateIsLonger) {
  const std::vector<double> groundtruth = {1.0, 2.0};
  const std::vector<double> estimate = {0.0, 0.875, 1.0625, 1.5, 2.125};
  const Association association =
      AssociateLikeEvo(groundtruth, estimate, 0.25, 0.0);
  EXPECT_EQ(association.groundtruth_indices, (Indices{0, 1}));
  EXPECT_EQ(association.estimate_indices, (Indices{2, 4}));
}

TEST(AssociateLikeEvo, AddsTheTimeOffsetToEstimateStamps) {
  const std::vector<double> groundtruth = {10.0, 11.0, 12.0, 13.0};
  const std::vector<double> estimate = {0.0, 1.0, 2.0};
  EXPECT_EQ(AssociateLikeEvo(groundtruth, estimate, 0.01, 0.0).size(), 0u);
  const Association shifted =
      AssociateLikeEvo(groundtruth, estimate, 0.01, 11.0);
  EXPECT_EQ(shifted.estimate_indices, (Indices{0, 1, 2}));
  EXPECT_EQ(shifted.groundtruth_indices, (Indices{1, 2, 3}));
  // Same when the ground truth is the shorter list (offset then applies to it
  // with the opposite sign, as evo does).
  const Association reverse =
      AssociateLikeEvo(estimate, groundtruth, 0.01, -11.0);
  EXPECT_EQ(reverse.groundtruth_indices, (Indices{0, 1, 2}));
  EXPECT_EQ(reverse.estimate_indices, (Indices{1, 2, 3}));
}

TEST(AssociateLikeTum, IsGreedyOneToOneWithAStrictBound) {
  const std::vector<double> groundtruth = {1.0, 1.25, 3.0};
  const std::vector<double> estimate = {1.125, 1.1875, 3.5};
  // Candidates < 0.5: (1.0,1.125)=.125 (1.0,1.1875)=.1875 (1.25,1.125)=.125
  // (1.25,1.1875)=.0625; 3.0-3.5 = 0.5 is not < 0.5.
  const Association association =
      AssociateLikeTum(groundtruth, estimate, 0.5, 0.0);
  // Smallest first: (1.25, 1.1875); then (1.0, 1.125).
  EXPECT_EQ(association.groundtruth_indices, (Indices{0, 1}));
  EXPECT_EQ(association.estimate_indices, (Indices{0, 1}));
}

TEST(AssociateLikeTum, BreaksEqualDifferencesByGroundTruthStamp) {
  const std::vector<double> groundtruth = {1.0, 2.0};
  const std::vector<double> estimate = {1.5};
  const Association association =
      AssociateLikeTum(groundtruth, estimate, 0.75, 0.0);
  EXPECT_EQ(association.groundtruth_indices, (Indices{0}));
  EXPECT_EQ(association.estimate_indices, (Indices{0}));
}

TEST(AssociateLikeTum, AddsTheTimeOffsetToEstimateStamps) {
  const std::vector<double> groundtruth = {5.0, 6.0};
  const std::vector<double> estimate = {0.0, 1.0};
  const Association association =
      AssociateLikeTum(groundtruth, estimate, 0.02, 5.0);
  EXPECT_EQ(association.groundtruth_indices, (Indices{0, 1}));
  EXPECT_EQ(association.estimate_indices, (Indices{0, 1}));
}

// Acceptance 1: pair counts of evo (2174, EXPECTED_ATE.md [evo-doc]) and TUM's
// evaluate_ate.py (2223 compared_pose_pairs, [evo-doc]) on fr2_desk.
TEST(AssociationOnFr2Desk, ReproducesEvoAndTumPairCounts) {
  const Trajectory groundtruth = ReadTumTrajectory(
      testing::SharedPath("data/evo_test_data/fr2_desk_groundtruth.txt"));
  const Trajectory estimate = ReadTumTrajectory(
      testing::SharedPath("data/evo_test_data/fr2_desk_ORB.txt"));
  EXPECT_EQ(AssociateLikeEvo(
                groundtruth.timestamps_s, estimate.timestamps_s, 0.01, 0.0)
                .size(),
            2174u);
  const Association tum = AssociateLikeTum(
      groundtruth.timestamps_s, estimate.timestamps_s, 0.02, 0.0);
  EXPECT_EQ(tum.size(), 2223u);
  for (size_t k = 1; k < tum.size(); ++k) {
    ASSERT_LT(tum.groundtruth_indices[k - 1], tum.groundtruth_indices[k]);
  }
}

// Acceptance 4: the first of the 17 fr3 frames is 67 ms before the ground
// truth starts, so it stays unmatched at 0.01 s; the other 16 match.
TEST(AssociationOnFr3Subset, FirstFrameStaysUnmatched) {
  const Trajectory groundtruth = ReadTumTrajectory(testing::SharedPath(
      "data/tum_fr3_long_office_household_subset/groundtruth.txt"));
  std::vector<double> frame_stamps;
  for (const auto& entry :
       std::filesystem::directory_iterator(testing::SharedPath(
           "data/tum_fr3_long_office_household_subset/rgb"))) {
    frame_stamps.push_back(std::stod(entry.path().stem().string()));
  }
  std::sort(frame_stamps.begin(), frame_stamps.end());
  ASSERT_EQ(frame_stamps.size(), 17u);
  EXPECT_GT(groundtruth.timestamps_s.front() - frame_stamps.front(), 0.06);
  const Association association =
      AssociateLikeEvo(groundtruth.timestamps_s, frame_stamps, 0.01, 0.0);
  ASSERT_EQ(association.size(), 16u);
  EXPECT_EQ(association.estimate_indices.front(), 1u);
}

}  // namespace
}  // namespace vggt_slam
