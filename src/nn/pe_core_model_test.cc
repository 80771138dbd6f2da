// Parity of the PE-Core network against tests/fixtures/pe_core (the official
// perception_models code in float32 with tiny random weights; README): the
// intermediates and embeddings of the image tower on three real frames and
// on a 6 x 8 grid, the text tower on the fixture texts, and the parameter
// names and shapes of PE-Core-B16-224 and L14-336 against the official
// state_dict. Tolerances are the README's measured errors with headroom.
#include "pe_core_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>

#include "test_fixtures.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/fixture_tensors.h"

namespace vggt_slam::nn {
namespace {

using testing::FixtureTensor;
using testing::MaxAbsDiff;
using testing::RecordError;

std::filesystem::path PeFixture(const std::string& name) {
  return vggt_slam::testing::RepoFixture("pe_core", name);
}

const TensorSource& Io() {
  static const vggt_slam::testing::FixtureTensors io(
      PeFixture("pe_core_tiny.io.safetensors"));
  return io;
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

// The reference ran all 32 positions of every row; alone, a row runs only up
// to its own end token.
TEST(PeTextParityTest, RowsAloneMatchTheFullContextReference) {
  c10::InferenceMode guard;
  const at::Tensor tokens = FixtureTensor(Io(), "text.tokens");
  const at::Tensor reference = FixtureTensor(Io(), "text.features");
  const at::Tensor ends = tokens.argmax(-1);
  ASSERT_LT(ends.min().item<int64_t>(), 4);  // a short text is among them
  double worst = 0;
  for (int64_t i = 0; i < tokens.size(0); ++i) {
    const at::Tensor row = TinyModel().TextFeatures(tokens.narrow(0, i, 1));
    const double error = MaxAbsDiff(row, reference.narrow(0, i, 1));
    worst = std::max(worst, error);
    EXPECT_LT(error, 1e-5) << "text " << i << ", end token at "
                           << ends[i].item<int64_t>();
  }
  RecordError("text.features.rows_alone", worst);
}

// Rows of 3 and 12 ids padded to 32, embedded alone (3 and 12 positions),
// together (12) and beside a row whose end token is the 32nd id (the full
// context): the same embeddings each time.
TEST(PeTextTruncationTest, EqualsTheFullContextOnPaddedRows) {
  c10::InferenceMode guard;
  const PeCoreModel& model = TinyModel();
  const int64_t context = model.config().text.context_length;
  constexpr int64_t kStart = 49406, kEnd = 49407;
  at::manual_seed(13);
  const at::Tensor words = at::randint(1, kStart, {3, context}, at::kLong);
  at::Tensor rows = at::zeros({3, context}, at::kLong);
  const int64_t lengths[] = {3, 12, context};
  for (int64_t i = 0; i < 3; ++i) {
    rows[i].narrow(0, 0, lengths[i]).copy_(words[i].narrow(0, 0, lengths[i]));
    rows[i][0] = kStart;
    rows[i][lengths[i] - 1] = kEnd;
  }
  const at::Tensor full = model.EncodeTokens(rows);
  const at::Tensor pair = model.EncodeTokens(rows.narrow(0, 0, 2));
  for (int64_t i = 0; i < 2; ++i) {
    const at::Tensor alone = model.EncodeTokens(rows.narrow(0, i, 1));
    EXPECT_LT(MaxAbsDiff(alone, full.narrow(0, i, 1)), 1e-6) << i;
    EXPECT_LT(MaxAbsDiff(pair.narrow(0, i, 1), full.narrow(0, i, 1)), 1e-6)
        << i;
  }
  // The two short rows are different texts.
  EXPECT_GT(MaxAbsDiff(full[0], full[1]), 1e-2);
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
