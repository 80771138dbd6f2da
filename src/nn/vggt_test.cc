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

TEST(VggtPredictorTest, MatchScoreOfBothFixturePairs) {
  const VggtPredictor predictor(TinyOptions());
  const auto io = SafetensorsFile::Open(Fixture("attn_tiny.io.safetensors"));
  std::ifstream json_file(Fixture("attn_tiny.json"));
  const nlohmann::json json = nlohmann::json::parse(json_file);
  for (const std::string pair : {"identical", "unrelated"}) {
    for (int layer : {22, 23}) {
      const VggtPredictor::MatchResult result =
          predictor.Match(Frames(*io, pair + ".images"), layer);
      const double expected =
          json["alpha_per_block"][pair][layer].get<double>();
      EXPECT_NEAR(result.score.alpha, expected, 1e-5) << pair << " " << layer;
      EXPECT_EQ(result.qk.num_heads, 4);
      EXPECT_EQ(result.qk.tokens_per_frame, 33);
      EXPECT_EQ(result.qk.patch_start, 5);
      EXPECT_EQ(result.score.gamma.size(), 28u);
    }
  }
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

// bf16 against the float32 reference, in both head precisions. The bounds
// are about twice the errors measured on this fixture (see the printed
// values): pose_enc 0.012 / 0.012, depth relative 0.031 / 0.047 with heads
// in fp32 / bf16.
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

INSTANTIATE_TEST_SUITE_P(
    Heads,
    Bf16Test,
    ::testing::Values(Bf16Case{HeadPrecision::kFp32, 0.025, 0.06},
                      Bf16Case{HeadPrecision::kCompute, 0.025, 0.1}));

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
