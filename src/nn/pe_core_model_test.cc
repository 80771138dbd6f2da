// Parity of the PE-Core network against tests/fixtures/pe_core (the official
// perception_models code in float32 with tiny random weights; README): the
// intermediates and embeddings of the image tower on three real frames and
// on a 6 x 8 grid, the text tower on the fixture texts, and the parameter
// names and shapes of PE-Core-B16-224 and L14-336 against the official
// state_dict. Tolerances are the README's measured errors with headroom.
#include "pe_core_model.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "test_fixtures.h"
#include "vggt_slam/io/safetensors.h"

namespace vggt_slam::nn {
namespace {

using testing::FixtureTensor;
using testing::MaxAbsDiff;
using testing::RecordError;

std::filesystem::path PeFixture(const std::string& name) {
  return vggt_slam::testing::SourceDir() / "tests/fixtures/pe_core" / name;
}

const SafetensorsFile& Io() {
  static const auto io =
      SafetensorsFile::Open(PeFixture("pe_core_tiny.io.safetensors"));
  return *io;
}

// The tiny model with the fixture weights, in float32.
const PeCoreModel& TinyModel() {
  static const PeCoreModel* model = [] {
    auto* m = new PeCoreModel(
        LoadPeCoreConfig(vggt_slam::testing::SourceDir() /
                         "models/configs/pe-core-tiny-test.json"));
    LoadCheckpoint(
        m->params(),
        SafetensorsFile::Open(PeFixture("pe_core_tiny.weights.safetensors")),
        {},
        "pe-core-tiny-test",
        PeCorePlacement(at::kFloat, at::kCPU));
    return m;
  }();
  return *model;
}

void ExpectClose(const std::string& key,
                 const at::Tensor& actual,
                 double tolerance) {
  const double error = MaxAbsDiff(actual, FixtureTensor(Io(), key));
  RecordError(key, error);
  EXPECT_LT(error, tolerance) << key;
}

class PeVisionParityTest : public ::testing::TestWithParam<std::string> {};

TEST_P(PeVisionParityTest, MatchesReferenceIntermediates) {
  c10::InferenceMode guard;
  const std::string p = GetParam() + ".";
  PeVisionDebug debug;
  const at::Tensor features =
      TinyModel().vision()(FixtureTensor(Io(), p + "input"), &debug);
  // README: measured <= 6e-7 (libtorch 2.11) and <= 2.2e-6 (1.13).
  ExpectClose(p + "patch_embed", debug.patch_embed, 1e-5);
  ExpectClose(p + "pos_embed", debug.pos_embed, 1e-6);
  ExpectClose(p + "block0_out", debug.block0_out, 1e-5);
  ExpectClose(p + "pooled", debug.pooled, 1e-5);
  ExpectClose(p + "features", features, 1e-5);
  ExpectClose(p + "embeddings", PeL2Normalize(features), 1e-6);
}

// Three real frames at the 6 x 6 training grid, and random inputs at 6 x 8
// (resampled positions, a non-square RoPE grid).
INSTANTIATE_TEST_SUITE_P(Inputs,
                         PeVisionParityTest,
                         ::testing::Values("images", "wide"));

TEST(PeTextParityTest, MatchesReferenceFeaturesAndEmbeddings) {
  c10::InferenceMode guard;
  const at::Tensor tokens = FixtureTensor(Io(), "text.tokens");
  const at::Tensor features = TinyModel().TextFeatures(tokens);
  ExpectClose("text.features", features, 1e-5);
  ExpectClose("text.embeddings", TinyModel().EncodeTokens(tokens), 1e-6);
}

TEST(PeRopeTest, ClassTokenIsUnrotatedAndAxesAreXThenY) {
  const at::Tensor angles =
      PeRopeAngles(16, 2, 3, true, 10000.0, at::TensorOptions());
  ASSERT_EQ(angles.sizes(), (std::vector<int64_t>{1, 7, 16}));
  EXPECT_EQ(angles[0][0].abs().max().item<float>(), 0.0f);
  // Token (y=1, x=2) is row 1 + 1 * 3 + 2 = 6; positions count from 1, and
  // the first frequency is 1: x angle 3, y angle 2, each for a pair.
  EXPECT_FLOAT_EQ(angles[0][6][0].item<float>(), 3.0f);
  EXPECT_FLOAT_EQ(angles[0][6][1].item<float>(), 3.0f);
  EXPECT_FLOAT_EQ(angles[0][6][8].item<float>(), 2.0f);
}

class PeCoreKeysTest : public ::testing::TestWithParam<std::string> {};

// Every parameter of the official CLIP.from_config(name).state_dict(), with
// its shape and in its order (pe_core_keys.json; the causal mask is a
// non-persistent buffer and not listed).
TEST_P(PeCoreKeysTest, DeclaresExactlyTheOfficialKeys) {
  std::ifstream in(PeFixture("pe_core_keys.json"));
  const nlohmann::json keys = nlohmann::json::parse(in)[GetParam()];
  std::string config_name = GetParam();
  for (char& c : config_name) c = static_cast<char>(std::tolower(c));
  const PeCoreModel model(
      LoadPeCoreConfig(vggt_slam::testing::SourceDir() / "models/configs" /
                       (config_name + ".json")));
  const ParamList& params = model.params();
  ASSERT_EQ(params.size(), keys.size());
  for (size_t i = 0; i < params.size(); ++i) {
    EXPECT_EQ(params[i].name, keys[i][0].get<std::string>()) << i;
    EXPECT_EQ(params[i].shape, keys[i][1].get<std::vector<int64_t>>())
        << params[i].name;
  }
}

INSTANTIATE_TEST_SUITE_P(RealDims,
                         PeCoreKeysTest,
                         ::testing::Values("PE-Core-B16-224",
                                           "PE-Core-L14-336"),
                         [](const auto& info) {
                           std::string name = info.param;
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

}  // namespace
}  // namespace vggt_slam::nn
