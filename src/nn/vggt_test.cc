// The public VggtPredictor on the tiny fixture model: its outputs must be the
// reference's (fixtures (d) and (f) of ../shared/fixtures/vggt).
#include "vggt_slam/nn/vggt.h"

#include <gtest/gtest.h>
#include <torch/version.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

std::filesystem::path Fixture(const std::string& name) {
  return testing::SharedPath("fixtures/vggt/" + name);
}

VggtOptions TinyOptions() {
  VggtOptions options;
  options.model_path = Fixture("vggt_tiny.weights.safetensors");
  options.model_config = "models/configs/vggt-tiny-test.json";
  options.device = ParseComputeDevice(testing::TestDeviceName());
  options.precision = Precision::kFp32;
  return options;
}

std::vector<float> Floats(const SafetensorsFile& file,
                          const std::string& name) {
  const TensorView& view = file.Get(name);
  const auto* data = reinterpret_cast<const float*>(view.data);
  return {data, data + view.NumElements()};
}

ImageBatch Frames(const SafetensorsFile& file, const std::string& name) {
  const TensorView& view = file.Get(name);  // (1, S, 3, H, W)
  ImageBatch batch;
  batch.num_images = static_cast<int>(view.shape[1]);
  batch.height = static_cast<int>(view.shape[3]);
  batch.width = static_cast<int>(view.shape[4]);
  batch.pixels = Floats(file, name);
  return batch;
}

double MaxAbsDiff(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  if (a.size() != b.size()) return INFINITY;
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    worst = std::max(worst, std::abs(static_cast<double>(a[i]) - b[i]));
  }
  return worst;
}

TEST(VggtPredictorTest, PredictMatchesTheReferenceModel) {
  VggtOptions options = TinyOptions();
  options.point_head = true;
  const VggtPredictor predictor(options);
  EXPECT_EQ(predictor.device(), ParseComputeDevice(testing::TestDeviceName()));
  EXPECT_EQ(predictor.precision(), Precision::kFp32);
  const auto io = SafetensorsFile::Open(Fixture("vggt_tiny.io.safetensors"));
  const VggtPrediction p = predictor.Predict(Frames(*io, "images"));
  EXPECT_EQ(p.num_frames, 3);
  EXPECT_EQ(p.height, 56);
  EXPECT_EQ(p.width, 98);
  // README tolerances.
  EXPECT_LT(MaxAbsDiff(p.pose_enc, Floats(*io, "pose_enc")), 1e-5);
  EXPECT_LT(MaxAbsDiff(p.extrinsic, Floats(*io, "extrinsic")), 1e-5);
  EXPECT_LT(MaxAbsDiff(p.intrinsic, Floats(*io, "intrinsic")), 1e-4);
  EXPECT_LT(MaxAbsDiff(p.depth, Floats(*io, "depth")), 2e-4);
  EXPECT_LT(MaxAbsDiff(p.depth_conf, Floats(*io, "depth_conf")), 5e-5);
  EXPECT_LT(MaxAbsDiff(p.world_points, Floats(*io, "world_points")), 5e-4);
  EXPECT_LT(MaxAbsDiff(p.world_points_conf, Floats(*io, "world_points_conf")),
            5e-5);
}

TEST(VggtPredictorTest, DepthOnlyRunSkipsThePointHead) {
  const VggtPredictor predictor(TinyOptions());
  const auto io = SafetensorsFile::Open(Fixture("vggt_tiny.io.safetensors"));
  const VggtPrediction p = predictor.Predict(Frames(*io, "images"));
  EXPECT_TRUE(p.world_points.empty());
  EXPECT_LT(MaxAbsDiff(p.depth, Floats(*io, "depth")), 2e-4);
}

nlohmann::json Json(const std::string& name) {
  std::ifstream file(Fixture(name));
  return nlohmann::json::parse(file);
}

// The released formula (README §2g) from the q/k our network captures, for
// every global block, and the default layer's 33 ratios.
TEST(VggtPredictorTest, ReleasedMatchScoreOfBothFixturePairs) {
  const VggtPredictor predictor(TinyOptions());
  const auto io = SafetensorsFile::Open(Fixture("attn_tiny.io.safetensors"));
  const nlohmann::json json = Json("attn_tiny.upstream.json");
  for (const std::string pair : {"identical", "unrelated"}) {
    const ImageBatch frames = Frames(*io, pair + ".images");
    for (int layer = 0; layer < 24; ++layer) {
      const VggtPredictor::MatchResult result = predictor.Match(frames, layer);
      // README's 1e-5 is for alpha ~ 1. Our q/k differ from the stored ones
      // by up to 1e-4 and the logits are not scaled by 1/sqrt(d), so the
      // error grows with alpha (unrelated block 14, alpha 3.83: 1.1e-5);
      // match_score_test holds the formula itself to 1e-5 on the stored q/k.
      const double expected =
          json["alpha_per_block"][pair][layer].get<double>();
      EXPECT_NEAR(result.score.alpha, expected, 1e-5 * std::max(1.0, expected))
          << pair << " " << layer;
    }
    const VggtPredictor::MatchResult result =
        predictor.Match(frames, kDefaultMatchLayer);
    EXPECT_EQ(result.qk.num_heads, 4);
    EXPECT_EQ(result.qk.tokens_per_frame, 33);
    EXPECT_EQ(result.qk.patch_start, 5);
    const nlohmann::json& ratios = json["ratio_block_21"][pair];
    ASSERT_EQ(result.score.ratio.size(), ratios.size());
    for (size_t j = 0; j < ratios.size(); ++j) {
      EXPECT_NEAR(result.score.ratio[j], ratios[j].get<double>(), 1e-5)
          << pair << " query " << j;
    }
    EXPECT_NEAR(
        result.score.alpha, json["alpha_block_21"][pair].get<double>(), 1e-5);
  }
}

TEST(VggtPredictorTest, PaperMatchScoreOfBothFixturePairs) {
  const VggtPredictor predictor(TinyOptions());
  const auto io = SafetensorsFile::Open(Fixture("attn_tiny.io.safetensors"));
  const nlohmann::json json = Json("attn_tiny.json");
  MatchScoreOptions paper;
  paper.formula = MatchFormula::kPaper;
  for (const std::string pair : {"identical", "unrelated"}) {
    for (int layer : {21, 22, 23}) {
      const VggtPredictor::MatchResult result =
          predictor.Match(Frames(*io, pair + ".images"), layer, paper);
      const double expected =
          json["alpha_per_block"][pair][layer].get<double>();
      EXPECT_NEAR(result.score.alpha, expected, 1e-5) << pair << " " << layer;
      EXPECT_EQ(result.score.gamma.size(), 28u);
    }
  }
}

// One pass gives both the loop-pair prediction and the match score, equal to
// what the two separate calls give.
TEST(VggtPredictorTest, PredictPairIsPredictAndMatchInOnePass) {
  const VggtPredictor predictor(TinyOptions());
  const auto io = SafetensorsFile::Open(Fixture("attn_tiny.io.safetensors"));
  const nlohmann::json json = Json("attn_tiny.upstream.json");
  const ImageBatch frames = Frames(*io, "unrelated.images");
  EXPECT_EQ(predictor.num_forward_passes(), 0);
  const VggtPredictor::PairResult pair = predictor.PredictPair(frames);
  EXPECT_EQ(predictor.num_forward_passes(), 1);
  EXPECT_NEAR(pair.match.score.alpha,
              json["alpha_block_21"]["unrelated"].get<double>(),
              1e-5);
  const VggtPrediction alone = predictor.Predict(frames);
  const VggtPredictor::MatchResult match = predictor.Match(frames);
  EXPECT_EQ(predictor.num_forward_passes(), 3);
  EXPECT_EQ(pair.prediction.num_frames, 2);
  EXPECT_LT(MaxAbsDiff(pair.prediction.pose_enc, alone.pose_enc), 1e-6);
  EXPECT_LT(MaxAbsDiff(pair.prediction.depth, alone.depth), 1e-6);
  EXPECT_LT(MaxAbsDiff(pair.match.qk.q, match.qk.q), 1e-6);
  EXPECT_NEAR(pair.match.score.alpha, match.score.alpha, 1e-9);
  MatchScoreOptions paper;
  paper.formula = MatchFormula::kPaper;
  EXPECT_NEAR(
      predictor.PredictPair(frames, 23, paper).match.score.alpha,
      Json("attn_tiny.json")["alpha_per_block"]["unrelated"][23].get<double>(),
      1e-5);
  EXPECT_THROW(predictor.PredictPair(frames, 24), InputError);
}

double MaxRelDiff(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  if (a.size() != b.size()) return INFINITY;
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    worst = std::max(
        worst, std::abs(static_cast<double>(a[i]) - b[i]) / std::abs(b[i]));
  }
  return worst;
}

// bf16 against the float32 reference, in both head precisions. Each bound
// is about twice the error measured on this fixture (the test prints it):
//   libtorch 2.11 (fused attention): pose_enc 0.0067 / 0.0075, depth
//     relative 0.010 / 0.031 with the heads in fp32 / bf16;
//   libtorch 1.13 (explicit attention, scores kept in bf16; its heads stay
//     fp32 either way): pose_enc 0.015, depth relative 0.078.
struct Bf16Case {
  HeadPrecision heads;
  double pose_bound;
  double depth_rel_bound;
};

class Bf16Test : public ::testing::TestWithParam<Bf16Case> {};

TEST_P(Bf16Test, StaysCloseToFloat32) {
  VggtOptions options = TinyOptions();
  options.precision = Precision::kBf16;
  options.heads_precision = GetParam().heads;
  const VggtPredictor predictor(options);
  EXPECT_EQ(predictor.precision(), Precision::kBf16);
  const auto io = SafetensorsFile::Open(Fixture("vggt_tiny.io.safetensors"));
  const VggtPrediction p = predictor.Predict(Frames(*io, "images"));
  const double pose = MaxAbsDiff(p.pose_enc, Floats(*io, "pose_enc"));
  const double depth = MaxRelDiff(p.depth, Floats(*io, "depth"));
  std::cout << "  heads " << HeadPrecisionName(GetParam().heads)
            << " (in compute precision: "
            << predictor.heads_in_compute_precision() << "): pose_enc max abs "
            << pose << ", depth max rel " << depth << "\n";
  EXPECT_LT(pose, GetParam().pose_bound);
  EXPECT_LT(depth, GetParam().depth_rel_bound);
}

constexpr bool kFused = TORCH_VERSION_MAJOR >= 2;
INSTANTIATE_TEST_SUITE_P(Heads,
                         Bf16Test,
                         ::testing::Values(Bf16Case{HeadPrecision::kFp32,
                                                    kFused ? 0.015 : 0.03,
                                                    kFused ? 0.02 : 0.15},
                                           Bf16Case{HeadPrecision::kCompute,
                                                    kFused ? 0.015 : 0.03,
                                                    kFused ? 0.06 : 0.15}),
                         [](const ::testing::TestParamInfo<Bf16Case>& info) {
                           return std::string(
                               HeadPrecisionName(info.param.heads));
                         });

TEST(VggtPredictorTest, HeadPrecisionResolves) {
  VggtOptions options = TinyOptions();
  options.precision = Precision::kFp32;
  options.heads_precision = HeadPrecision::kCompute;
  // fp32 compute: the heads are fp32 whatever is asked.
  EXPECT_FALSE(VggtPredictor(options).heads_in_compute_precision());
  options.precision = Precision::kBf16;
  options.heads_precision = HeadPrecision::kFp32;
  EXPECT_FALSE(VggtPredictor(options).heads_in_compute_precision());
  options.heads_precision = HeadPrecision::kAuto;
  const VggtPredictor automatic(options);
  if (automatic.device() == ComputeDevice::kCuda) {
    EXPECT_FALSE(automatic.heads_in_compute_precision());  // the reference's
  } else {
    // bf16 CPU convolutions exist from libtorch 2.0 on.
    EXPECT_EQ(automatic.heads_in_compute_precision(), TORCH_VERSION_MAJOR >= 2);
  }
  EXPECT_EQ(ParseHeadPrecision("compute"), HeadPrecision::kCompute);
  EXPECT_THROW(ParseHeadPrecision("bf16"), InputError);
}

TEST(VggtPredictorTest, RejectsBadInputsClearly) {
  const VggtPredictor predictor(TinyOptions());
  ImageBatch odd;
  odd.num_images = 1;
  odd.height = 50;
  odd.width = 98;
  odd.pixels.assign(odd.FrameSize(), 0.5f);
  EXPECT_THROW(predictor.Predict(odd), InputError);
  const auto io = SafetensorsFile::Open(Fixture("attn_tiny.io.safetensors"));
  EXPECT_THROW(predictor.Match(Frames(*io, "identical.images"), 24),
               InputError);
  VggtOptions wrong = TinyOptions();
  wrong.model_path = Fixture("dinov2_tiny.weights.safetensors");
  try {
    VggtPredictor bad(wrong);
    ADD_FAILURE() << "loaded a DINO-only checkpoint";
  } catch (const InputError& error) {
    EXPECT_NE(
        std::string(error.what()).find("missing (aggregator.camera_token"),
        std::string::npos)
        << error.what();
  }
  if (predictor.device() == ComputeDevice::kCpu) {
    VggtOptions fp16 = TinyOptions();
    fp16.precision = Precision::kFp16;
    EXPECT_THROW(VggtPredictor{fp16}, InputError);
  }
}

}  // namespace
}  // namespace vggt_slam
