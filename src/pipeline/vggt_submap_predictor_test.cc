#include "vggt_slam/pipeline/vggt_submap_predictor.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "vggt_slam/io/image.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

// The reference is a direct VggtPredictor call on the reference loader's
// batch (nn/preprocess.h PreprocessImages, parity-tested against VGGT's
// Python loader): the submap predictor must give exactly its outputs, with
// frame 0's pose moved to the identity and each frame cut back to its own
// grid.
VggtOptions TinyOptions() {
  VggtOptions options;
  options.model_path =
      testing::SharedPath("fixtures/vggt/vggt_tiny.weights.safetensors");
  options.model_config =
      testing::SourceDir() / "models/configs/vggt-tiny-test.json";
  options.device = ComputeDevice::kCpu;
  options.precision = Precision::kFp32;
  return options;
}

KeyframeImage Keyframe(int frame, int keyframe_index) {
  char name[48];
  std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", frame);
  KeyframeImage keyframe;
  keyframe.keyframe_index = keyframe_index;
  keyframe.input_index = frame;
  keyframe.image_name = name;
  keyframe.path = testing::SharedPath("data/sevenscenes_redkitchen") / name;
  keyframe.timestamp_s = 0.5 * frame;
  keyframe.image = ReadImage(keyframe.path);
  return keyframe;
}

// Rows [first, first + count) of an image.
ImageU8 Rows(const ImageU8& image, int first, int count) {
  ImageU8 rows;
  rows.width = image.width;
  rows.height = count;
  rows.channels = image.channels;
  const size_t row_bytes = static_cast<size_t>(image.width) * image.channels;
  rows.pixels.assign(image.pixels.begin() + first * row_bytes,
                     image.pixels.begin() + (first + count) * row_bytes);
  return rows;
}

Eigen::Matrix4d CamFromWorld(const VggtPrediction& out, int frame) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = out.extrinsic[frame * 12 + r * 4 + c];
  }
  return m;
}

// Frame f of `prediction` against frame f of the direct output, whose rows
// [top, top + height) are that frame's grid.
void ExpectFrameIsDirect(const FramePrediction& frame,
                         const VggtPrediction& out,
                         int f,
                         int top,
                         int height) {
  ASSERT_EQ(frame.width(), out.width);
  ASSERT_EQ(frame.height(), height);
  const size_t plane = static_cast<size_t>(out.height) * out.width;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < out.width; ++u) {
      const size_t i = f * plane + static_cast<size_t>(v + top) * out.width + u;
      ASSERT_EQ(frame.depth(v, u), out.depth[i]) << f << " " << v << " " << u;
      ASSERT_EQ(frame.confidence(v, u), out.depth_conf[i]);
    }
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      const double direct = out.intrinsic[f * 9 + r * 3 + c];
      // The principal point moves up by the padding rows removed.
      EXPECT_EQ(frame.intrinsics(r, c),
                r == 1 && c == 2 ? direct - top : direct)
          << r << c;
    }
  }
  // Relative to frame 0: E_f E_0^-1 (the network's rotations are unit
  // quaternions, so re-orthonormalising them moves nothing beyond float
  // rounding).
  const Eigen::Matrix4d expected =
      CamFromWorld(out, f) * CamFromWorld(out, 0).inverse();
  EXPECT_LT((frame.cam_from_world.matrix() - expected).cwiseAbs().maxCoeff(),
            1e-5)
      << "frame " << f;
  EXPECT_NEAR(frame.cam_from_world.linear().determinant(), 1.0, 1e-12);
}

class VggtSubmapPredictorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    submap_predictor_ = new VggtSubmapPredictor(TinyOptions());
    direct_ = new VggtPredictor(TinyOptions());
  }
  static void TearDownTestSuite() {
    delete submap_predictor_;
    delete direct_;
  }
  static VggtSubmapPredictor* submap_predictor_;
  static VggtPredictor* direct_;
};
VggtSubmapPredictor* VggtSubmapPredictorTest::submap_predictor_ = nullptr;
VggtPredictor* VggtSubmapPredictorTest::direct_ = nullptr;

TEST_F(VggtSubmapPredictorTest, SameSizeFramesGiveTheDirectPrediction) {
  const std::vector<KeyframeImage> keyframes = {
      Keyframe(0, 7), Keyframe(15, 8), Keyframe(30, 9)};
  std::vector<const KeyframeImage*> frames;
  std::vector<ImageU8> images;
  for (const KeyframeImage& keyframe : keyframes) {
    frames.push_back(&keyframe);
    images.push_back(keyframe.image);
  }
  PredictorTiming timing;
  const SubmapPrediction prediction =
      submap_predictor_->PredictSubmap(frames, 3, false, &timing);
  const VggtPrediction out = direct_->Predict(PreprocessImages(images));
  EXPECT_EQ(out.height, 392);
  EXPECT_GT(timing.network_s, 0.0);
  EXPECT_GT(timing.preprocess_s, 0.0);
  EXPECT_EQ(prediction.submap_index, 3);
  EXPECT_FALSE(prediction.is_loop_closure);
  ASSERT_EQ(prediction.frames.size(), 3u);
  EXPECT_TRUE(prediction.frames[0].cam_from_world.matrix().isIdentity(1e-12));
  for (int f = 0; f < 3; ++f) {
    const FramePrediction& frame = prediction.frames[f];
    EXPECT_EQ(frame.keyframe_index, 7 + f);
    EXPECT_EQ(frame.image_name, keyframes[f].image_name);
    EXPECT_EQ(frame.timestamp_s, keyframes[f].timestamp_s);
    ExpectFrameIsDirect(frame, out, f, 0, out.height);
  }
}

TEST_F(VggtSubmapPredictorTest, MixedHeightsArePaddedAndCutBack) {
  // 640x480 -> 518x392; 640x360 -> 518x294 (291.4 rounded to 21 x 14), so
  // the loader pads the second with (392 - 294) / 2 = 49 white rows on top.
  const KeyframeImage tall = Keyframe(0, 0);
  KeyframeImage wide = Keyframe(45, 1);
  wide.image = Rows(wide.image, 60, 360);
  const SubmapPrediction prediction =
      submap_predictor_->PredictSubmap({&tall, &wide}, 0, true, nullptr);
  EXPECT_TRUE(prediction.is_loop_closure);
  const VggtPrediction out =
      direct_->Predict(PreprocessImages({tall.image, wide.image}));
  ASSERT_EQ(out.height, 392);
  ASSERT_EQ(prediction.frames.size(), 2u);
  ExpectFrameIsDirect(prediction.frames[0], out, 0, 0, 392);
  ExpectFrameIsDirect(prediction.frames[1], out, 1, 49, 294);
}

TEST_F(VggtSubmapPredictorTest, MatchScoreIsTheDirectAlpha) {
  const KeyframeImage query = Keyframe(300, 0);
  const KeyframeImage retrieved = Keyframe(10, 1);
  PredictorTiming timing;
  const double alpha = submap_predictor_->MatchScore(query, retrieved, &timing);
  const double direct =
      direct_->Match(PreprocessImages({query.image, retrieved.image}))
          .score.alpha;
  EXPECT_EQ(alpha, direct);
  EXPECT_GT(timing.network_s, 0.0);
  // Query first: the score is not symmetric, so the order is checked.
  const double swapped =
      direct_->Match(PreprocessImages({retrieved.image, query.image}))
          .score.alpha;
  EXPECT_NE(alpha, swapped);
}

// One pass gives what PredictSubmap and MatchScore give separately.
TEST_F(VggtSubmapPredictorTest, LoopPairIsPredictSubmapAndMatchScore) {
  const KeyframeImage query = Keyframe(300, 0);
  const KeyframeImage retrieved = Keyframe(10, 1);
  PredictorTiming timing;
  const LoopPairPrediction pair =
      submap_predictor_->PredictLoopPair(query, retrieved, 7, &timing);
  EXPECT_GT(timing.network_s, 0.0);
  EXPECT_EQ(pair.submap.submap_index, 7);
  EXPECT_TRUE(pair.submap.is_loop_closure);
  EXPECT_EQ(pair.alpha,
            submap_predictor_->MatchScore(query, retrieved, nullptr));
  const SubmapPrediction separate =
      submap_predictor_->PredictSubmap({&query, &retrieved}, 7, true, nullptr);
  ASSERT_EQ(pair.submap.frames.size(), 2u);
  for (size_t f = 0; f < 2; ++f) {
    EXPECT_EQ(pair.submap.frames[f].keyframe_index,
              separate.frames[f].keyframe_index);
    EXPECT_EQ(pair.submap.frames[f].depth, separate.frames[f].depth);
    EXPECT_TRUE(pair.submap.frames[f].cam_from_world.isApprox(
        separate.frames[f].cam_from_world, 1e-9));
  }
  // The released formula at block 21, as the library computes it.
  const double direct =
      direct_->Match(PreprocessImages({query.image, retrieved.image}), 21)
          .score.alpha;
  EXPECT_EQ(pair.alpha, direct);
}

TEST_F(VggtSubmapPredictorTest, DescribeNamesTheNetwork) {
  const std::string text = submap_predictor_->Describe();
  EXPECT_NE(text.find("vggt-tiny-test"), std::string::npos) << text;
  EXPECT_NE(text.find("vggt_tiny.weights.safetensors"), std::string::npos);
  EXPECT_NE(text.find("cpu"), std::string::npos);
  EXPECT_NE(text.find("fp32"), std::string::npos);
}

TEST(VggtSubmapPredictor, MatchLayerMustBeAGlobalBlock) {
  // The tiny network has 24 global blocks: 0..23.
  for (int layer : {-1, 24}) {
    try {
      VggtSubmapPredictor predictor(TinyOptions(), layer);
      FAIL() << "layer " << layer << " accepted";
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find("0..23"), std::string::npos)
          << error.what();
    }
  }
  VggtSubmapPredictor last(TinyOptions(), 23);
  EXPECT_NE(last.Describe().find("vggt-tiny-test"), std::string::npos);
}

TEST(VggtSubmapPredictor, MissingWeightsAreAnInputError) {
  VggtOptions options = TinyOptions();
  options.model_path = testing::MakeTempDir("vggt_submap") / "none.safetensors";
  EXPECT_THROW(VggtSubmapPredictor(options, 22), InputError);
}

}  // namespace
}  // namespace vggt_slam
