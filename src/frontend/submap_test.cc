#include "vggt_slam/frontend/submap.h"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <utility>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
using testing::Contains;

FramePrediction FrameWithConfidence(std::initializer_list<float> values) {
  FramePrediction frame;
  frame.confidence.resize(1, static_cast<int>(values.size()));
  int i = 0;
  for (float value : values) frame.confidence(0, i++) = value;
  frame.depth = ImageF::Ones(1, frame.confidence.cols());
  return frame;
}

TEST(ConfidenceThreshold, MatchesNumpyLinearPercentilePlusEpsilon) {
  SubmapPrediction submap;
  submap.frames.push_back(FrameWithConfidence({8, 1, 5, 3}));
  submap.frames.push_back(FrameWithConfidence({2, 7, 4, 6}));
  // numpy.percentile([1..8], 25) = 1 + 0.25 * 7 = 2.75.
  EXPECT_NEAR(ConfidenceThreshold(submap, 25.0), 2.75 + 1e-6, 1e-6);
  EXPECT_NEAR(ConfidenceThreshold(submap, 0.0), 1.0 + 1e-6, 1e-7);
  EXPECT_NEAR(ConfidenceThreshold(submap, 100.0), 8.0 + 1e-6, 1e-6);
  // Position 0.5 * 7 = 3.5 lies between 4 and 5.
  EXPECT_NEAR(ConfidenceThreshold(submap, 50.0), 4.5 + 1e-6, 1e-6);
}

TEST(ConfidenceThreshold, RejectsBadInputNamingTheSubmap) {
  SubmapPrediction submap;
  submap.submap_index = 4;
  submap.frames.push_back(
      FrameWithConfidence({1, std::numeric_limits<float>::quiet_NaN()}));
  try {
    ConfidenceThreshold(submap, 25.0);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("submap 4, frame 0"),
              std::string::npos)
        << error.what();
  }
  SubmapPrediction empty;
  EXPECT_THROW(ConfidenceThreshold(empty, 25.0), InputError);
  submap.frames[0] = FrameWithConfidence({1, 2});
  EXPECT_THROW(ConfidenceThreshold(submap, 101.0), InputError);
}

TEST(PointInCamera, BackProjectsWithTheInverseIntrinsics) {
  FramePrediction frame;
  frame.depth = ImageF::Constant(4, 6, 2.0f);
  frame.intrinsics << 100, 0, 3, 0, 120, 2, 0, 0, 1;
  const Eigen::Vector3d point = PointInCamera(frame, 5, 1);
  EXPECT_NEAR(point.x(), 2.0 * (5 - 3) / 100.0, 1e-12);
  EXPECT_NEAR(point.y(), 2.0 * (1 - 2) / 120.0, 1e-12);
  EXPECT_NEAR(point.z(), 2.0, 1e-12);
}

FramePrediction CleanFrame(int width, int height, double x) {
  FramePrediction frame;
  frame.depth = ImageF::Constant(height, width, 2.0f);
  frame.confidence = ImageF::Constant(height, width, 5.0f);
  frame.intrinsics << 300, 0, width / 2.0, 0, 310, height / 2.0, 0, 0, 1;
  frame.cam_from_world.translation() = Eigen::Vector3d(x, 0, 0);
  return frame;
}

TEST(RepairPrediction, CleanPredictionIsUntouched) {
  SubmapPrediction submap;
  submap.frames = {CleanFrame(8, 6, 0.0), CleanFrame(8, 6, 1.0)};
  const SubmapPrediction before = submap;
  std::vector<std::string> fallbacks;
  RepairPrediction(&submap, &fallbacks);
  EXPECT_TRUE(fallbacks.empty());
  for (size_t f = 0; f < 2; ++f) {
    EXPECT_TRUE(submap.frames[f].depth == before.frames[f].depth);
    EXPECT_TRUE(submap.frames[f].confidence == before.frames[f].confidence);
    EXPECT_TRUE(submap.frames[f].intrinsics == before.frames[f].intrinsics);
    EXPECT_TRUE(submap.frames[f].cam_from_world.matrix() ==
                before.frames[f].cam_from_world.matrix());
  }
}

TEST(RepairPrediction, NonFiniteValuesAreReplacedAndReported) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  SubmapPrediction submap;
  submap.frames = {CleanFrame(8, 6, 0.0),
                   CleanFrame(8, 6, 1.0),
                   CleanFrame(8, 6, 2.0),
                   CleanFrame(8, 6, 3.0)};
  // Frame 0: two bad depths, one bad confidence, and a non-finite pose.
  submap.frames[0].depth(1, 2) = nan;
  submap.frames[0].depth(5, 7) = -inf;
  submap.frames[0].confidence(0, 0) = inf;
  submap.frames[0].cam_from_world.translation().x() = nan;
  // Frame 1: a negative focal length; frame 2: a NaN principal point and a
  // NaN rotation; frame 3: fine.
  submap.frames[1].intrinsics(1, 1) = -310;
  submap.frames[2].intrinsics(0, 2) = nan;
  submap.frames[2].cam_from_world.linear()(0, 1) = nan;
  std::vector<std::string> fallbacks;
  RepairPrediction(&submap, &fallbacks);

  const FramePrediction& f0 = submap.frames[0];
  for (const auto& [v, u] : {std::pair{1, 2}, {5, 7}, {0, 0}}) {
    EXPECT_EQ(f0.depth(v, u), 0.0f) << v << "," << u;
    EXPECT_EQ(f0.confidence(v, u), 0.0f) << v << "," << u;
  }
  // Every other pixel is unchanged.
  EXPECT_EQ((f0.depth.array() == 2.0f).count(), 8 * 6 - 3);
  EXPECT_EQ((f0.confidence.array() == 5.0f).count(), 8 * 6 - 3);
  EXPECT_TRUE(f0.cam_from_world.matrix().isIdentity(0.0));

  // Grid width as the focal length, principal point at the centre.
  Eigen::Matrix3d fallback_k;
  fallback_k << 8, 0, 4, 0, 8, 3, 0, 0, 1;
  EXPECT_TRUE(submap.frames[1].intrinsics == fallback_k);
  EXPECT_TRUE(submap.frames[2].intrinsics == fallback_k);
  // Frame 2 takes frame 1's pose; frame 1 and 3 keep theirs.
  EXPECT_EQ(submap.frames[2].cam_from_world.translation().x(), 1.0);
  EXPECT_EQ(submap.frames[1].cam_from_world.translation().x(), 1.0);
  EXPECT_EQ(submap.frames[3].cam_from_world.translation().x(), 3.0);
  EXPECT_TRUE(submap.frames[3].intrinsics == CleanFrame(8, 6, 3).intrinsics);

  ASSERT_EQ(fallbacks.size(), 3u);
  EXPECT_TRUE(Contains(fallbacks[0], "3 pixels")) << fallbacks[0];
  EXPECT_TRUE(Contains(fallbacks[1], "frames 1,2")) << fallbacks[1];
  EXPECT_TRUE(Contains(fallbacks[2], "frames 0,2")) << fallbacks[2];
  // Repairing again finds nothing.
  std::vector<std::string> again;
  RepairPrediction(&submap, &again);
  EXPECT_TRUE(again.empty());
}

}  // namespace
}  // namespace vggt_slam
