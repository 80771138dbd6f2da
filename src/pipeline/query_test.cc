// The ranking and RunQuery on a hand-made embeddings file with the tiny
// PE-Core model: the text tower's scores, the outputs, and the refusals.
#include "vggt_slam/pipeline/query.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "vggt_slam/io/image.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

TEST(RankByCosineTest, BestFirstTiesByRowAndTopKClamped) {
  DescriptorMatrix rows(4, 2);
  rows << 1, 0,    //
      0, 1,        //
      0.6f, 0.8f,  //
      0, 1;
  const std::vector<std::pair<int, float>> ranked =
      RankByCosine(rows, {0.0f, 1.0f}, 3);
  ASSERT_EQ(ranked.size(), 3u);
  EXPECT_EQ(ranked[0].first, 1);
  EXPECT_EQ(ranked[1].first, 3);
  EXPECT_EQ(ranked[2].first, 2);
  EXPECT_FLOAT_EQ(ranked[2].second, 0.8f);
  EXPECT_EQ(RankByCosine(rows, {1.0f, 0.0f}, 10).size(), 4u);
}

TEST(QueryOptionsTest, EmptyTextAndBadCountsAreNamed) {
  QueryOptions options;
  options.input_path = "/out";
  options.text = "backpack";
  std::string why;
  EXPECT_TRUE(options.Check(&why)) << why;
  options.text = " \t";
  EXPECT_FALSE(options.Check(&why));
  EXPECT_TRUE(testing::Contains(why, "--text")) << why;
  options.text = "backpack";
  options.top_k = 0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_TRUE(testing::Contains(why, "--top_k")) << why;
}

fs::path TinyModel() {
  return testing::SourceDir() /
         "tests/fixtures/pe_core/pe_core_tiny.weights.safetensors";
}

fs::path TinyConfig() {
  return testing::SourceDir() / "models/configs/pe-core-tiny-test.json";
}

// OUT/semantic with three real frames embedded by the tiny model.
struct Reconstruction {
  fs::path out;
  std::vector<std::vector<float>> rows;
  std::vector<float> text;  // "a kitchen"
};

Reconstruction MakeReconstruction(const std::string& model_id_override) {
  PeCoreOptions pe_core;
  pe_core.model_path = TinyModel();
  pe_core.model_config = TinyConfig();
  pe_core.device = ComputeDevice::kCpu;
  const PeCoreEncoder encoder(pe_core);
  Reconstruction made;
  made.out = testing::MakeTempDir("query_unit");
  KeyframeEmbeddings embeddings;
  embeddings.model_id =
      model_id_override.empty() ? encoder.ModelId() : model_id_override;
  embeddings.config_name = encoder.config().name;
  embeddings.model_path = TinyModel();
  embeddings.model_config = TinyConfig();
  std::vector<ImageU8> images;
  for (int k = 0; k < 3; ++k) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", 100 * k);
    const fs::path path =
        testing::SharedPath("data/sevenscenes_redkitchen") / name;
    images.push_back(ReadImage(path));
    embeddings.keyframes.push_back({k, name, path, 0, k});
  }
  made.rows = encoder.EmbedImages(images);
  embeddings.embeddings.resize(3, encoder.EmbeddingDim());
  for (int k = 0; k < 3; ++k) {
    for (int d = 0; d < encoder.EmbeddingDim(); ++d) {
      embeddings.embeddings(k, d) = made.rows[k][d];
    }
  }
  WriteKeyframeEmbeddings(KeyframeEmbeddingsPath(made.out), embeddings);
  made.text = encoder.EmbedTexts({"a kitchen"}).front();
  return made;
}

TEST(RunQueryTest, ScoresAreTheTextTowersCosinesAndOutputsAreWritten) {
  const Reconstruction made = MakeReconstruction("");
  QueryOptions options;
  options.input_path = made.out;
  options.text = "a kitchen";
  options.top_k = 2;
  options.device = ComputeDevice::kCpu;
  const QueryResult result = RunQuery(options);
  EXPECT_EQ(result.num_keyframes, 3);
  ASSERT_EQ(result.matches.size(), 2u);
  std::vector<float> scores;
  for (const std::vector<float>& row : made.rows) {
    float dot = 0.0f;
    for (size_t d = 0; d < row.size(); ++d) dot += row[d] * made.text[d];
    scores.push_back(dot);
  }
  float previous = 2.0f;
  for (const QueryMatch& match : result.matches) {
    EXPECT_NEAR(match.score, scores[match.keyframe.keyframe_index], 1e-6f);
    EXPECT_LE(match.score, previous);
    previous = match.score;
  }
  EXPECT_EQ(result.tokens.size(), 32u);
  EXPECT_EQ(result.json_path, made.out / "semantic" / "query.json");
  const json written = json::parse(ReadTextFile(result.json_path));
  EXPECT_EQ(written.at("text"), "a kitchen");
  EXPECT_EQ(written.at("matches").size(), 2u);
  EXPECT_EQ(written.at("matches")[0].at("image_name"),
            result.matches[0].keyframe.image_name);
  // Two 256x192 tiles with their labels, side by side.
  const ImageU8 sheet = ReadImage(made.out / "semantic" / "query.png");
  EXPECT_EQ(sheet.width, 8 + 2 * (256 + 8));
  EXPECT_EQ(sheet.height, 8 + 192 + 44 + 8);
}

TEST(RunQueryTest, EmptyTextNoEmbeddingsAndOtherModelsAreRefused) {
  QueryOptions options;
  options.device = ComputeDevice::kCpu;
  options.input_path = testing::MakeTempDir("query_unit_none");
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { RunQuery(options); }), "--text"));
  options.text = "backpack";
  EXPECT_TRUE(
      testing::Contains(testing::InputErrorOf([&] { RunQuery(options); }),
                        "the reconstruction has no keyframe embeddings"));
  options.input_path =
      MakeReconstruction("pe-core-tiny-test@0000000000000000").out;
  const std::string error = testing::InputErrorOf([&] { RunQuery(options); });
  EXPECT_TRUE(testing::Contains(
      error,
      "come from model pe-core-tiny-test@0000000000000000, the text "
      "tower of"))
      << error;
}

}  // namespace
}  // namespace vggt_slam
