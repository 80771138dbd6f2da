// End-to-end tests of `vggt-slam query` (issue 13 item 5): a small
// reconstruction of 7-Scenes frames by the simulator with the tiny PE-Core
// model's keyframe embeddings, queried by the built binary; the ranking must
// be the one computed here from the nn API alone.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/nn/pe_core.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

std::string Quoted(const fs::path& path) { return "'" + path.string() + "'"; }

testing::CommandResult Cli(const std::string& arguments) {
  return testing::RunCommand(Quoted(testing::CliPath()) + " " + arguments);
}

PeCoreOptions TinyPeCore() {
  PeCoreOptions options;
  options.model_path =
      testing::SourceDir() /
      "tests/fixtures/pe_core/pe_core_tiny.weights.safetensors";
  options.model_config =
      testing::SourceDir() / "models/configs/pe-core-tiny-test.json";
  options.device = ComputeDevice::kCpu;
  return options;
}

class QueryCommandTest : public ::testing::Test {
 protected:
  // One reconstruction for every test: frames 0-160 (every 8th) in 4-frame
  // submaps.
  static void SetUpTestSuite() {
    const fs::path dataset = testing::SharedPath("data/sevenscenes_redkitchen");
    const fs::path images = testing::MakeTempDir("query_in");
    for (int frame = 0; frame <= 160; frame += 8) {
      char name[64];
      std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", frame);
      fs::create_symlink(dataset / name, images / name);
    }
    out_ = new fs::path(testing::MakeTempDir("query_out"));
    const testing::CommandResult run =
        Cli("reconstruct --quiet --device cpu --predictor sim --sim_noise none "
            "--submap_size 4 --sim_dataset_path " +
            Quoted(dataset) + " --image_path " + Quoted(images) +
            " --output_path " + Quoted(*out_) + " --semantic_model_path " +
            Quoted(TinyPeCore().model_path) + " --semantic_model_config " +
            Quoted(TinyPeCore().model_config));
    ASSERT_EQ(run.exit_code, 0) << run.err;
  }
  static void TearDownTestSuite() { delete out_; }

  static const fs::path& Out() { return *out_; }

 private:
  static fs::path* out_;
};
fs::path* QueryCommandTest::out_ = nullptr;

void ExpectOneLineError(const testing::CommandResult& result,
                        const std::string& named) {
  EXPECT_EQ(result.exit_code, 1) << result.err;
  EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1)
      << result.err;
  EXPECT_EQ(result.err.rfind("vggt-slam query: error: ", 0), 0u) << result.err;
  EXPECT_NE(result.err.find(named), std::string::npos) << result.err;
}

TEST_F(QueryCommandTest, RankingIsTheCosineOfTheTextAndEveryKeyframe) {
  const std::string text = "a kitchen counter";
  const fs::path json_path = testing::MakeTempDir("query_q") / "q.json";
  const testing::CommandResult run =
      Cli("query --device cpu --top_k 4 --input_path " + Quoted(Out()) +
          " --text '" + text + "' --output_path " + Quoted(json_path));
  ASSERT_EQ(run.exit_code, 0) << run.err;

  // Independently: every keyframe image (the trajectory's frames, by the
  // embeddings file's names) and the text through PeCoreEncoder.
  const auto file = SafetensorsFile::Open(Out() / "semantic" /
                                          "keyframe_embeddings.safetensors");
  const json keyframes =
      json::parse(file->metadata().at("semantic")).at("keyframes");
  const PeCoreEncoder encoder(TinyPeCore());
  const std::vector<float> query = encoder.EmbedTexts({text}).front();
  std::vector<std::pair<float, int>> expected;
  for (const json& keyframe : keyframes) {
    const std::vector<float> row =
        encoder
            .EmbedImages(
                {ReadImage(keyframe.at("image_path").get<std::string>())})
            .front();
    float score = 0.0f;
    for (size_t d = 0; d < row.size(); ++d) score += row[d] * query[d];
    expected.emplace_back(-score, keyframe.at("keyframe_index").get<int>());
  }
  std::sort(expected.begin(), expected.end());

  const json written = json::parse(std::ifstream(json_path));
  EXPECT_EQ(written.at("text"), text);
  EXPECT_EQ(written.at("keyframes"), keyframes.size());
  const json& matches = written.at("matches");
  ASSERT_EQ(matches.size(), 4u);
  for (size_t i = 0; i < matches.size(); ++i) {
    EXPECT_EQ(matches[i].at("rank"), i + 1);
    EXPECT_EQ(matches[i].at("keyframe_index"), expected[i].second) << i;
    EXPECT_NEAR(matches[i].at("score").get<double>(), -expected[i].first, 1e-5);
    const std::string name = matches[i].at("image_name");
    EXPECT_NE(run.out.find("  " + std::to_string(i + 1) + "  "),
              std::string::npos);
    EXPECT_NE(run.out.find(name), std::string::npos) << run.out;
  }
  const ImageU8 sheet = ReadImage(json_path.parent_path() / "q.png");
  EXPECT_EQ(sheet.width, 8 + 4 * (256 + 8));
  EXPECT_NE(run.out.find("wrote " + json_path.string()), std::string::npos);
}

TEST_F(QueryCommandTest, PrintTokensPrintsTheClipTokenIds) {
  const std::string text = "A Red BACKPACK, 2 chairs!";
  const testing::CommandResult run =
      Cli("query --device cpu --print_tokens 1 --input_path " + Quoted(Out()) +
          " --text '" + text + "' --output_path " +
          Quoted(testing::MakeTempDir("query_tokens") / "q.json"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::string line = "tokens:";
  const PeCoreEncoder encoder(TinyPeCore());
  for (int64_t id : encoder.tokenizer().Tokenize(text)) {
    line += " " + std::to_string(id);
  }
  EXPECT_NE(run.out.find(line + "\n"), std::string::npos) << run.out;
}

TEST_F(QueryCommandTest, EmptyTextIsRefused) {
  ExpectOneLineError(Cli("query --input_path " + Quoted(Out()) + " --text ''"),
                     "--text");
}

TEST_F(QueryCommandTest, ReconstructionWithoutEmbeddingsIsRefused) {
  const fs::path copy = testing::MakeTempDir("query_no_embeddings");
  fs::copy(Out() / "report.json", copy / "report.json");
  ExpectOneLineError(
      Cli("query --input_path " + Quoted(copy) + " --text backpack"),
      "the reconstruction has no keyframe embeddings");
}

// Other weights (one byte of a small tensor changed) have another model id.
TEST_F(QueryCommandTest, TextTowerOfAnotherModelIsRefused) {
  const auto tiny = SafetensorsFile::Open(TinyPeCore().model_path);
  std::vector<NamedTensor> tensors;
  bool changed = false;
  for (const std::string& name : tiny->names()) {
    const TensorView& view = tiny->Get(name);
    NamedTensor tensor{name, view.dtype, view.shape, {}};
    tensor.bytes.assign(view.data, view.data + view.num_bytes);
    if (!changed && view.num_bytes >= 2 && view.num_bytes < 4096) {
      tensor.bytes[0] ^= std::byte{1};  // the lowest mantissa bit
      changed = true;
    }
    tensors.push_back(std::move(tensor));
  }
  ASSERT_TRUE(changed);
  const fs::path other =
      testing::MakeTempDir("query_other_model") / "other.safetensors";
  WriteSafetensors(other, tensors);
  ExpectOneLineError(
      Cli("query --device cpu --input_path " + Quoted(Out()) +
          " --text backpack --semantic_model_path " + Quoted(other)),
      "come from model pe-core-tiny-test@");
}

}  // namespace
}  // namespace vggt_slam
