// Parity of the DINOv2 ViT against fixture (a) of ../shared/fixtures/vggt:
// the reference DinoVisionTransformer (embed 64, depth 2, 4 heads, 4
// registers) on three input sizes, in float32.
#include "vit.h"

#include <gtest/gtest.h>

#include "test_fixtures.h"
#include "weights.h"

namespace vggt_slam::nn {
namespace {

using testing::FixtureTensor;
using testing::MaxAbsDiff;
using testing::OpenFixture;

VitConfig TinyDinoConfig() {
  VitConfig config;
  config.embed_dim = 64;
  config.depth = 2;
  config.num_heads = 4;
  return config;
}

class VitParityTest : public ::testing::TestWithParam<std::string> {};

TEST_P(VitParityTest, MatchesReferenceForwardFeatures) {
  c10::InferenceMode guard;
  ParamList params;
  VisionTransformer vit(Scope(&params, ""), TinyDinoConfig());
  LoadCheckpoint(params,
                 OpenFixture("dinov2_tiny.weights.safetensors"),
                 {},
                 "dinov2-tiny",
                 [](const ParamSlot&) { return Placement{}; });
  const auto io = OpenFixture("dinov2_tiny.io.safetensors");
  const std::string t = GetParam();
  const VitFeatures out =
      vit.ForwardFeatures(FixtureTensor(*io, "x_" + t), /*keep_debug=*/true);
  // README tolerance for DINO tokens: 1e-4 abs (fp32 vs fp64 is 4.5e-6).
  constexpr double kTolerance = 1e-4;
  EXPECT_LT(
      MaxAbsDiff(out.pos_embed, FixtureTensor(*io, t + ".pos_embed_interp")),
      kTolerance);
  EXPECT_LT(MaxAbsDiff(out.tokens_block0_in,
                       FixtureTensor(*io, t + ".tokens_block0_in")),
            kTolerance);
  EXPECT_LT(MaxAbsDiff(out.prenorm, FixtureTensor(*io, t + ".x_prenorm")),
            kTolerance);
  EXPECT_LT(
      MaxAbsDiff(out.cls_token, FixtureTensor(*io, t + ".x_norm_clstoken")),
      kTolerance);
  EXPECT_LT(MaxAbsDiff(out.register_tokens,
                       FixtureTensor(*io, t + ".x_norm_regtokens")),
            kTolerance);
  const double patch_error = MaxAbsDiff(
      out.patch_tokens, FixtureTensor(*io, t + ".x_norm_patchtokens"));
  EXPECT_LT(patch_error, kTolerance);
  testing::RecordError(t + ".patch_tokens_max_abs_error", patch_error);
}

// a: 5x7 grid, b: 28x37 (VGGT's 4:3 grid), c: 3x3 (square, still resized).
INSTANTIATE_TEST_SUITE_P(Inputs,
                         VitParityTest,
                         ::testing::Values("a", "b", "c"));

TEST(VitTest, DeclaresDinoKeysInStateDictOrder) {
  ParamList params;
  VitConfig config = TinyDinoConfig();
  VisionTransformer vit(Scope(&params, "p."), config);
  ASSERT_GE(params.size(), 8u);
  EXPECT_EQ(params[0].name, "p.cls_token");
  EXPECT_EQ(params[1].name, "p.pos_embed");
  EXPECT_EQ(params[1].shape, (std::vector<int64_t>{1, 1 + 37 * 37, 64}));
  EXPECT_EQ(params[2].name, "p.register_tokens");
  EXPECT_EQ(params[3].name, "p.mask_token");
  EXPECT_EQ(params[4].name, "p.patch_embed.proj.weight");
  EXPECT_EQ(params.back().name, "p.norm.bias");
  // Without registers (SALAD's ViT-B/14) there is no register_tokens entry.
  config.num_register_tokens = 0;
  ParamList plain;
  VisionTransformer no_registers(Scope(&plain, ""), config);
  EXPECT_EQ(plain.size(), params.size() - 1);
  EXPECT_EQ(plain[2].name, "mask_token");
}

TEST(VitTest, PosEmbeddingResizeForms) {
  c10::InferenceMode guard;
  ParamList params;
  VitConfig config = TinyDinoConfig();
  config.num_register_tokens = 0;
  config.interpolate_antialias = false;
  config.interpolate_offset = 0.1;  // SALAD's DINOv2 ViT-B/14 settings
  VisionTransformer vit(Scope(&params, ""), config);
  InitRandomWeights(
      params, 3, 1.0, [](const ParamSlot&) { return Placement{}; });
  // A square input of the training size uses the stored table as is.
  const at::Tensor table = vit.InterpolatePosEncoding(518, 518);
  EXPECT_EQ(table.data_ptr(), params[1].tensor->data_ptr());
  // Scale factors (16 + 0.1) / 37 give a 16 x 16 grid for 224 x 224 input;
  // the class embedding is kept as is.
  const at::Tensor resized = vit.InterpolatePosEncoding(224, 224);
  EXPECT_EQ(resized.sizes(), (std::vector<int64_t>{1, 1 + 16 * 16, 64}));
  EXPECT_TRUE(at::equal(resized.select(1, 0), table.select(1, 0)));
  const VitFeatures out = vit.ForwardFeatures(at::randn({2, 3, 224, 224}));
  EXPECT_EQ(out.patch_tokens.sizes(), (std::vector<int64_t>{2, 256, 64}));
  EXPECT_EQ(out.register_tokens.size(1), 0);
}

}  // namespace
}  // namespace vggt_slam::nn
