#include "keyframe_store.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/network_grid.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

const fs::path kFrame =
    testing::SharedPath("data/sevenscenes_redkitchen/frame-000000.color.jpg");

TEST(KeyframeStore, LoadsTheFileAgainAndMapsSubmapFrames) {
  KeyframeStore store;
  EXPECT_TRUE(store.empty());
  store.Add({4, "frame-000000.color.jpg", kFrame, 12.5, 640, 480});
  store.Add(
      {9, "missing.jpg", kFrame.parent_path() / "missing.jpg", 13.0, 640, 480});
  EXPECT_EQ(store.size(), 2);
  EXPECT_EQ(store.back().input_index, 9);
  const KeyframeImage keyframe = store.Load(0);
  EXPECT_EQ(keyframe.keyframe_index, 0);
  EXPECT_EQ(keyframe.input_index, 4);
  EXPECT_EQ(keyframe.image_name, "frame-000000.color.jpg");
  EXPECT_EQ(keyframe.timestamp_s, 12.5);
  const ImageU8 direct = ReadImage(kFrame);
  EXPECT_EQ(keyframe.image.width, 640);
  EXPECT_TRUE(keyframe.image.pixels == direct.pixels);
  EXPECT_THROW(store.Load(1), InputError);
  store.AddSubmap({0, 1, 2});
  store.AddSubmap({2, 3});
  EXPECT_EQ(store.KeyframeOf(1, 0), 2);
  EXPECT_EQ(store.KeyframeOf(0, 2), 2);
  EXPECT_THROW(store.KeyframeOf(2, 0), std::out_of_range);
}

FramePrediction GridFrame() {
  FramePrediction frame;
  frame.depth = ImageF::Constant(392, 518, 1.0001f);
  frame.confidence = ImageF::Constant(392, 518, 3.0f);
  frame.intrinsics << 400, 0, 259, 0, 400, 196, 0, 0, 1;
  return frame;
}

TEST(FinalizePrediction, RepairsSetsKnownIntrinsicsAndRounds) {
  KeyframeStore store;
  store.Add({0, "a.jpg", kFrame, 0.0, 640, 480});
  store.Add({1, "b.jpg", kFrame, 0.1, 640, 480});
  KeyframeImage a, b;
  a.keyframe_index = 0;
  b.keyframe_index = 1;
  SubmapPrediction prediction;
  prediction.frames = {GridFrame(), GridFrame()};
  prediction.frames[1].depth(0, 0) = std::numeric_limits<float>::quiet_NaN();
  ReconstructOptions options;
  options.camera_model = CameraModel::kKnown;
  options.intrinsics = {585.0, 585.0, 320.0, 240.0};
  std::vector<std::string> fallbacks;
  FinalizePrediction(options, store, {&a, &b}, &prediction, &fallbacks);
  ASSERT_EQ(fallbacks.size(), 1u);
  EXPECT_EQ(prediction.frames[1].depth(0, 0), 0.0f);
  const Eigen::Matrix3d known =
      KnownIntrinsicsOnGrid(options.intrinsics, 640, 480, 518, 392);
  EXPECT_TRUE(prediction.frames[0].intrinsics == known);
  // Half floats near 1 are 2^-10 apart: 1.0001 rounds to 1.
  EXPECT_EQ(prediction.frames[0].depth(5, 5), 1.0f);

  options.camera_model = CameraModel::kAuto;
  SubmapPrediction automatic;
  automatic.frames = {GridFrame(), GridFrame()};
  FinalizePrediction(options, store, {&a, &b}, &automatic, &fallbacks);
  EXPECT_EQ(automatic.frames[0].intrinsics(0, 0), 400.0);

  SubmapPrediction short_one;
  short_one.frames = {GridFrame()};
  EXPECT_THROW(
      FinalizePrediction(options, store, {&a, &b}, &short_one, &fallbacks),
      InputError);
}

}  // namespace
}  // namespace vggt_slam
