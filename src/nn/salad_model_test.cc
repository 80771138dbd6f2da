// Parity of the SALAD network against ../shared/fixtures/salad (the official
// serizba/salad + facebookresearch/dinov2 code in float32, random weights):
// (a) the DINOv2 backbone wrapper on three input sizes, (b) the aggregator in
// a tiny and the real dimensions, (c) the whole VPRModel on three images.
// Tolerances are the README's (section 5).
#include "salad_model.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "test_fixtures.h"
#include "vggt_slam/io/tensor_source.h"
#include "vggt_slam/util/error.h"
#include "weights.h"

namespace vggt_slam::nn {
namespace {

using testing::FixtureTensor;
using testing::MaxAbsDiff;
using testing::RecordError;

std::filesystem::path SaladFixture(const std::string& name) {
  return vggt_slam::testing::SharedPath("fixtures/salad/" + name);
}

std::shared_ptr<const SafetensorsFile> OpenSaladFixture(
    const std::string& name) {
  return SafetensorsFile::Open(SaladFixture(name));
}

Placement Float32(const ParamSlot&) { return Placement{}; }

// The ViT of fixture (a): dinov2_vitb14's constructor with embed 64, depth 3,
// 4 heads (README section 4).
VitConfig TinyBackboneConfig() {
  VitConfig vit = SaladConfig::DinoV2VitB14();
  vit.embed_dim = 64;
  vit.depth = 3;
  vit.num_heads = 4;
  return vit;
}

SaladConfig TinyVprConfig() {
  return LoadSaladConfig(vggt_slam::testing::SourceDir() /
                         "models/configs/salad-tiny-test.json");
}

// Max |a - b| recorded under `key` and checked against `tolerance`.
void ExpectClose(const std::string& key,
                 const at::Tensor& actual,
                 const at::Tensor& expected,
                 double tolerance) {
  const double error = MaxAbsDiff(actual, expected);
  RecordError(key, error);
  EXPECT_LT(error, tolerance) << key;
}

class SaladBackboneParityTest : public ::testing::TestWithParam<std::string> {};

TEST_P(SaladBackboneParityTest, MatchesReferenceWrapper) {
  c10::InferenceMode guard;
  const auto weights =
      OpenSaladFixture("salad_backbone_tiny.weights.safetensors");
  const auto io = OpenSaladFixture("salad_backbone_tiny.io.safetensors");
  const std::string t = GetParam();
  const at::Tensor input = FixtureTensor(*io, t + ".input");
  // README: 5e-5 for tokens, blocks, f and t; 1e-5 for the embedding.
  constexpr double kTokens = 5e-5;
  for (const bool norm : {true, false}) {
    ParamList params;
    // Fixture keys are relative to the wrapper: "model.*".
    const SaladBackbone backbone(
        Scope(&params, ""), TinyBackboneConfig(), norm);
    LoadCheckpoint(params, weights, {}, "salad-backbone-tiny", Float32);
    const SaladBackboneOutput out = backbone.Forward(input, true);
    const std::string prefix = norm ? t + "." : t + ".nonorm.";
    ExpectClose(
        prefix + "f", out.features, FixtureTensor(*io, prefix + "f"), kTokens);
    ExpectClose(
        prefix + "t", out.token, FixtureTensor(*io, prefix + "t"), kTokens);
    if (!norm) continue;
    ExpectClose(t + ".pos_embed_interp",
                out.vit.pos_embed,
                FixtureTensor(*io, t + ".pos_embed_interp"),
                1e-5);
    ExpectClose(t + ".tokens_in",
                out.vit.tokens_block0_in,
                FixtureTensor(*io, t + ".tokens_in"),
                kTokens);
    ASSERT_EQ(out.vit.block_outputs.size(), 3u);
    for (int i = 0; i < 3; ++i) {
      const std::string key = t + ".block" + std::to_string(i) + "_out";
      ExpectClose(
          key, out.vit.block_outputs[i], FixtureTensor(*io, key), kTokens);
    }
    ExpectClose(t + ".prenorm",
                out.vit.prenorm,
                FixtureTensor(*io, t + ".prenorm"),
                kTokens);
  }
}

// 16 x 16, 23 x 23 (the README evaluation size) and 16 x 22 patches.
INSTANTIATE_TEST_SUITE_P(Sizes,
                         SaladBackboneParityTest,
                         ::testing::Values("s224", "s322", "s224x308"));

struct AggregatorCase {
  std::string fixture;  // salad_aggregator_<fixture>.*
  std::string tag;
  SaladAggregatorConfig config;
};

void PrintTo(const AggregatorCase& c, std::ostream* out) {
  *out << c.fixture << "." << c.tag;
}

SaladAggregatorConfig AggregatorDims(int c, int m, int l, int g) {
  SaladAggregatorConfig config;
  config.num_channels = c;
  config.num_clusters = m;
  config.cluster_dim = l;
  config.token_dim = g;
  return config;
}

class SaladAggregatorParityTest
    : public ::testing::TestWithParam<AggregatorCase> {};

TEST_P(SaladAggregatorParityTest, MatchesReferenceIntermediates) {
  c10::InferenceMode guard;
  const AggregatorCase& c = GetParam();
  ParamList params;
  const SaladAggregator aggregator(Scope(&params, ""), c.config);
  LoadCheckpoint(params,
                 OpenSaladFixture("salad_aggregator_" + c.fixture +
                                  ".weights.safetensors"),
                 {},
                 "salad-aggregator",
                 Float32);
  const auto io =
      OpenSaladFixture("salad_aggregator_" + c.fixture + ".io.safetensors");
  const std::string t = c.tag + ".";
  const SaladAggregatorOutput out = aggregator.Forward(
      FixtureTensor(*io, t + "f"), FixtureTensor(*io, t + "t"), true);
  const std::string key = c.fixture + "." + t;
  ExpectClose(key + "cluster_features",
              out.cluster_features,
              FixtureTensor(*io, t + "cluster_features"),
              1e-5);
  ExpectClose(
      key + "scores", out.scores, FixtureTensor(*io, t + "scores"), 1e-5);
  ExpectClose(key + "token", out.token, FixtureTensor(*io, t + "token"), 1e-5);
  ExpectClose(key + "log_P", out.log_p, FixtureTensor(*io, t + "log_P"), 1e-5);
  ExpectClose(key + "P", out.p, FixtureTensor(*io, t + "P"), 1e-6);
  ExpectClose(
      key + "vlad_raw", out.vlad_raw, FixtureTensor(*io, t + "vlad_raw"), 1e-5);
  ExpectClose(key + "descriptor",
              out.descriptor,
              FixtureTensor(*io, t + "descriptor"),
              1e-6);
  EXPECT_EQ(out.descriptor.size(1), c.config.descriptor_dim());
  // Unit vectors, and every column of the transport plan (dustbin
  // included) sums to 1 after the final column update.
  EXPECT_LT((out.descriptor.norm(2, 1) - 1).abs().max().item<double>(), 1e-6);
  EXPECT_LT((at::exp(out.log_p).sum(1) - 1).abs().max().item<double>(), 1e-5);
}

INSTANTIATE_TEST_SUITE_P(
    Fixtures,
    SaladAggregatorParityTest,
    ::testing::Values(
        AggregatorCase{"tiny", "b2_16x16", AggregatorDims(32, 8, 16, 24)},
        AggregatorCase{"tiny", "b1_16x22", AggregatorDims(32, 8, 16, 24)},
        AggregatorCase{
            "realdims", "b1_16x16", AggregatorDims(768, 64, 128, 256)}),
    [](const auto& info) { return info.param.fixture + "_" + info.param.tag; });

TEST(SaladModelParityTest, EndToEndDescriptorsAndDistances) {
  c10::InferenceMode guard;
  const SaladModel model(TinyVprConfig());
  LoadCheckpoint(model.params(),
                 OpenSaladFixture("salad_vpr_tiny.weights.safetensors"),
                 {},
                 "salad-tiny-test",
                 Float32);
  const auto io = OpenSaladFixture("salad_vpr_tiny.io.safetensors");
  const at::Tensor input = FixtureTensor(*io, "input224");
  const SaladBackboneOutput features = model.backbone().Forward(input);
  ExpectClose("vpr.backbone.f",
              features.features,
              FixtureTensor(*io, "backbone.f"),
              5e-5);
  ExpectClose(
      "vpr.backbone.t", features.token, FixtureTensor(*io, "backbone.t"), 5e-5);
  for (const std::string size : {"", "322"}) {
    const at::Tensor descriptors = model.Forward(
        FixtureTensor(*io, "input" + (size.empty() ? "224" : size)));
    ExpectClose("vpr.descriptors" + size,
                descriptors,
                FixtureTensor(*io, "descriptors" + size),
                1e-6);
    // torch.cdist in float64, as the fixture computed it.
    const at::Tensor d = descriptors.to(at::kDouble);
    const at::Tensor distances = at::cdist(d, d).to(at::kFloat);
    ExpectClose(
        "vpr.pairwise_l2" + std::string(size.empty() ? "" : "_") + size,
        distances,
        FixtureTensor(
            *io, "pairwise_l2" + std::string(size.empty() ? "" : "_") + size),
        1e-6);
  }
}

// The released dino_salad.ckpt is a bare state_dict of the full model; its
// 188 keys, shapes and order are in salad_keys.tsv.
TEST(SaladModelTest, RealConfigDeclaresExactlyTheReleasedKeys) {
  const SaladModel model{SaladConfig{}};
  std::ifstream tsv(SaladFixture("salad_keys.tsv"));
  std::string line;
  std::getline(tsv, line);  // header
  size_t row = 0;
  int64_t total = 0;
  while (std::getline(tsv, line)) {
    std::istringstream fields(line);
    std::string name, shape;
    std::getline(fields, name, '\t');
    std::getline(fields, shape, '\t');
    ASSERT_LT(row, model.params().size()) << name;
    const ParamSlot& slot = model.params()[row++];
    EXPECT_EQ(slot.name, name);
    std::string declared;
    int64_t numel = 1;
    for (size_t i = 0; i < slot.shape.size(); ++i) {
      declared += (i ? "x" : "") + std::to_string(slot.shape[i]);
      numel *= slot.shape[i];
    }
    EXPECT_EQ(slot.shape.empty() ? "scalar" : declared, shape) << name;
    total += numel;
  }
  EXPECT_EQ(row, 188u);
  EXPECT_EQ(model.params().size(), 188u);
  EXPECT_EQ(total, 87991489);  // README section 2
}

// salad_vpr_tiny.ckpt (Lightning dict) and .pt (bare state_dict) hold the
// weights of the safetensors file: loading any of them must give the same
// parameters and bit-identical descriptors.
TEST(SaladModelTest, CheckpointFormatsGiveBitIdenticalDescriptors) {
  c10::InferenceMode guard;
  const auto io = OpenSaladFixture("salad_vpr_tiny.io.safetensors");
  const at::Tensor input = FixtureTensor(*io, "input224");
  const SaladModel reference(TinyVprConfig());
  LoadCheckpoint(
      reference.params(),
      OpenTensorFile(SaladFixture("salad_vpr_tiny.weights.safetensors")),
      {},
      "salad-tiny-test",
      Float32);
  const at::Tensor expected = reference.Forward(input);
  for (const std::string file : {"salad_vpr_tiny.ckpt", "salad_vpr_tiny.pt"}) {
    const SaladModel model(TinyVprConfig());
    LoadCheckpoint(model.params(),
                   OpenTensorFile(SaladFixture(file)),
                   {},
                   "salad-tiny-test",
                   Float32);
    for (size_t i = 0; i < model.params().size(); ++i) {
      EXPECT_TRUE(
          at::equal(*model.params()[i].tensor, *reference.params()[i].tensor))
          << file << ": " << model.params()[i].name;
    }
    EXPECT_TRUE(at::equal(model.Forward(input), expected)) << file;
  }
}

TEST(SaladModelTest, MismatchingCheckpointIsAnInputError) {
  // The real configuration against the tiny weights: every shape differs.
  const SaladModel model{SaladConfig{}};
  try {
    LoadCheckpoint(model.params(),
                   OpenTensorFile(SaladFixture("salad_vpr_tiny.pt")),
                   {},
                   "salad-dinov2-b14",
                   Float32);
    ADD_FAILURE() << "no error";
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("salad_vpr_tiny.pt"), std::string::npos) << message;
    EXPECT_NE(message.find("with the wrong shape"), std::string::npos)
        << message;
    EXPECT_NE(message.find("missing"), std::string::npos) << message;
  }
}

TEST(SaladModelTest, LowPrecisionStaysCloseToFloat32) {
  // bf16 matmuls (as the benchmark runs them) keep unit descriptors and
  // approximate the fixture's float32 values to bf16's 8-bit mantissa.
  c10::InferenceMode guard;
  const auto io = OpenSaladFixture("salad_vpr_tiny.io.safetensors");
  const SaladModel model(TinyVprConfig());
  LoadCheckpoint(model.params(),
                 OpenSaladFixture("salad_vpr_tiny.weights.safetensors"),
                 {},
                 "salad-tiny-test",
                 SaladPlacement(at::kBFloat16, at::kCPU));
  const at::Tensor descriptors = model.Forward(FixtureTensor(*io, "input224"));
  EXPECT_EQ(descriptors.scalar_type(), at::kFloat);
  EXPECT_LT((descriptors.norm(2, 1) - 1).abs().max().item<double>(), 1e-5);
  const double error =
      MaxAbsDiff(descriptors, FixtureTensor(*io, "descriptors"));
  RecordError("vpr.descriptors_bf16", error);
  EXPECT_LT(error, 5e-3);  // measured 7e-4
}

}  // namespace
}  // namespace vggt_slam::nn
