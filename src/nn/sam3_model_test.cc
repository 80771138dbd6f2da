// Parity of SAM 3's detector against tests/fixtures/sam3 (the official
// facebookresearch/sam3 code in float32 with tiny random weights; README):
// the intermediates of every stage on two real frames and their text
// prompts, and the parameter names and shapes of the released configuration
// against the official state_dict. Tolerances are the README's measured
// errors with headroom.
#include "sam3_model.h"

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "test_fixtures.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/fixture_tensors.h"

namespace vggt_slam::nn {
namespace {

using testing::FixtureTensor;
using testing::MaxAbsDiff;
using testing::RecordError;

std::filesystem::path Sam3Fixture(const std::string& name) {
  return vggt_slam::testing::RepoFixture("sam3", name);
}

const TensorSource& Io() {
  static const vggt_slam::testing::FixtureTensors io(
      Sam3Fixture("sam3_tiny.io.safetensors"));
  return io;
}

// The tiny model with the fixture weights, in float32.
const Sam3Model& TinyModel() {
  static const Sam3Model* model = [] {
    auto* m =
        new Sam3Model(LoadSam3Config(vggt_slam::testing::SourceDir() /
                                     "models/configs/sam3-tiny-test.json"));
    LoadCheckpoint(
        m->params(),
        SafetensorsFile::Open(Sam3Fixture("sam3_tiny.weights.safetensors")),
        {},
        "sam3-tiny-test",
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

class Sam3ParityTest : public ::testing::TestWithParam<std::string> {};

TEST_P(Sam3ParityTest, BackboneMatchesReference) {
  c10::InferenceMode guard;
  const std::string p = GetParam() + ".";
  const Sam3Backbone out =
      TinyModel().EncodeImage(FixtureTensor(Io(), p + "input").unsqueeze(0));
  ExpectClose(p + "vit.features", out.vit, 1e-5);
  ASSERT_EQ(out.levels.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    ExpectClose(p + "neck.level" + std::to_string(i), out.levels[i], 1e-5);
  }
  ExpectClose(p + "neck.pos2", out.positions, 1e-6);
}

TEST_P(Sam3ParityTest, TextEncoderMatchesReference) {
  c10::InferenceMode guard;
  const std::string p = GetParam() + ".";
  const at::Tensor tokens = FixtureTensor(Io(), p + "text.tokens");
  ExpectClose(p + "text.encoder_out", TinyModel().text().Encode(tokens), 1e-5);
  // The reference's features are sequence-first.
  ExpectClose(
      p + "text.features", TinyModel().text()(tokens).transpose(0, 1), 1e-5);
}

TEST_P(Sam3ParityTest, DetectorMatchesReference) {
  c10::InferenceMode guard;
  const std::string p = GetParam() + ".";
  const Sam3Model& model = TinyModel();
  const at::Tensor tokens = FixtureTensor(Io(), p + "text.tokens");
  EXPECT_TRUE(tokens.eq(0).to(at::kByte).equal(
      FixtureTensor(Io(), p + "text.padding_mask")));
  const Sam3Detection out = model.Detect(
      model.EncodeImage(FixtureTensor(Io(), p + "input").unsqueeze(0)), tokens);
  // The reference's sequences are sequence-first, its decoder outputs
  // (layers, queries, batch, .).
  ExpectClose(p + "geometry.features", out.geometry.transpose(0, 1), 1e-5);
  ExpectClose(p + "encoder.memory", out.memory.transpose(0, 1), 1e-5);
  ExpectClose(p + "decoder.hs", out.decoder.hs.transpose(1, 2), 1e-5);
  ExpectClose(p + "decoder.reference_boxes",
              out.decoder.reference_boxes.transpose(1, 2),
              1e-5);
  ExpectClose(p + "decoder.presence_logits",
              out.decoder.presence_logits.unsqueeze(1),
              1e-5);
  ExpectClose(p + "scoring.logits", out.scores, 1e-5);
  ExpectClose(p + "mask.pixel_embed", out.mask.pixel_embed, 1e-5);
  ExpectClose(p + "mask.semantic_seg", out.mask.semantic_seg, 1e-5);
  ExpectClose(p + "pred_masks", out.mask.masks, 3e-5);
  ExpectClose(p + "pred_logits", out.logits.unsqueeze(-1), 1e-5);
  ExpectClose(p + "pred_boxes", out.boxes, 1e-5);
  ExpectClose(p + "pred_boxes_xyxy", Sam3BoxesToXyxy(out.boxes), 1e-5);
  ExpectClose(p + "presence_logit", out.presence_logit.unsqueeze(-1), 1e-5);
  ExpectClose(p + "processor.scores",
              (out.logits.sigmoid() * out.presence_logit.sigmoid())[0],
              1e-6);
}

INSTANTIATE_TEST_SUITE_P(Frames,
                         Sam3ParityTest,
                         ::testing::Values("frame0", "frame1"));

// Every parameter of the released configuration has the official name and
// shape, and every official entry exists here but the complex RoPE buffers
// (recomputed, not loaded).
TEST(Sam3KeysTest, ReleasedConfigMatchesOfficialStateDict) {
  std::ifstream in(Sam3Fixture("sam3_keys.json"));
  ASSERT_TRUE(in) << "missing sam3_keys.json";
  const nlohmann::json keys = nlohmann::json::parse(in)["sam3"];
  std::map<std::string, std::vector<int64_t>> official;
  for (const auto& entry : keys) {
    official[entry[0].get<std::string>()] =
        entry[1].get<std::vector<int64_t>>();
  }
  const Sam3Model model{Sam3Config{}};
  std::map<std::string, std::vector<int64_t>> ours;
  for (const ParamSlot& slot : model.params()) ours[slot.name] = slot.shape;
  for (const auto& [name, shape] : ours) {
    const auto it = official.find(name);
    ASSERT_NE(it, official.end()) << name;
    EXPECT_EQ(shape, it->second) << name;
  }
  int64_t expected = 0;
  for (const auto& [name, shape] : official) {
    if (name.find(".freqs_cis") != std::string::npos) continue;
    ++expected;
    EXPECT_TRUE(ours.count(name)) << name;
  }
  EXPECT_EQ(static_cast<int64_t>(ours.size()), expected);
}

}  // namespace
}  // namespace vggt_slam::nn
