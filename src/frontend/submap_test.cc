#include "vggt_slam/frontend/submap.h"

#include <gtest/gtest.h>

#include <limits>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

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

}  // namespace
}  // namespace vggt_slam
