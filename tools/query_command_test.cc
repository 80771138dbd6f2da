// End-to-end tests of `vggt-slam query` (issue 13 item 5, issue 14 item 3):
// a small reconstruction of 7-Scenes frames by the simulator with the tiny
// PE-Core model's keyframe embeddings, queried by the built binary; the
// ranking, and the instances the tiny SAM 3 keeps, must be the ones computed
// here from the nn API alone.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/nn/pe_core.h"
#include "vggt_slam/nn/sam3.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/file.h"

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

Sam3Options TinySam3() {
  Sam3Options options;
  options.model_path =
      testing::SourceDir() / "tests/fixtures/sam3/sam3_tiny.weights.pt";
  options.model_config =
      testing::SourceDir() / "models/configs/sam3-tiny-test.json";
  options.device = ComputeDevice::kCpu;
  return options;
}

std::string TinySam3Flags() {
  return " --segmenter_model_path " + Quoted(TinySam3().model_path) +
         " --segmenter_model_config " + Quoted(TinySam3().model_config);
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

// Issue 14: from the best keyframe on, every instance SAM 3 keeps (here all
// of them: --keep_threshold 0) becomes a box, or a line saying why not.
TEST_F(QueryCommandTest, SegmenterBoxesEveryKeptInstanceOfTheBestKeyframe) {
  const std::string text = "a kitchen counter";
  const fs::path folder = testing::MakeTempDir("query_detect");
  const testing::CommandResult run =
      Cli("query --device cpu --input_path " + Quoted(Out()) + " --text '" +
          text + "' --output_path " + Quoted(folder / "q.json") +
          TinySam3Flags() + " --keep_threshold 0 --box pca");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json ranking = json::parse(std::ifstream(folder / "q.json"));
  const std::string best = ranking.at("matches").at(0).at("image_name");

  // Independently: the detector on the best keyframe's image file.
  const Sam3Detector detector(TinySam3());
  const Sam3Detections expected = detector.Detect(
      ReadImage(
          ranking.at("matches").at(0).at("image_path").get<std::string>()),
      text);
  const json written = json::parse(std::ifstream(folder / "q_detections.json"));
  EXPECT_EQ(written.at("text"), text);
  EXPECT_EQ(written.at("box"), "pca");
  const json& detections = written.at("detections");
  EXPECT_EQ(detections.size() + written.at("skipped").size(),
            static_cast<size_t>(expected.num_instances));
  ASSERT_GE(detections.size(), 1u) << written.dump(2);
  for (const json& detection : detections) {
    EXPECT_EQ(detection.at("image_name"), best);
    const int instance = detection.at("instance");
    ASSERT_GE(instance, 0);
    ASSERT_LT(instance, expected.num_instances);
    EXPECT_NEAR(
        detection.at("score").get<double>(), expected.scores[instance], 1e-5);
    EXPECT_NEAR(
        detection.at("presence").get<double>(), expected.presence, 1e-5);
    Eigen::Matrix3d rotation;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        rotation(r, c) = detection.at("rotation").at(r).at(c).get<double>();
      }
    }
    EXPECT_NEAR(rotation.determinant(), 1.0, 1e-9);
    EXPECT_GE(detection.at("num_points").get<int>(), 4);
  }
  EXPECT_NE(run.out.find("detect \"" + text + "\": " +
                         std::to_string(detections.size()) + " instances"),
            std::string::npos)
      << run.out;
  EXPECT_GT(ReadImage(folder / "q_detections.png").width, 0);
  EXPECT_GT(fs::file_size(folder / "q_detections.ply"), 0u);
}

// The best three keyframes: every detection belongs to exactly one object,
// objects never hold two detections of one keyframe, and the PLY holds the
// objects' points and boxes.
TEST_F(QueryCommandTest, DetectionsOfTheTopKeyframesAreMergedIntoObjects) {
  const fs::path folder = testing::MakeTempDir("query_merge");
  const testing::CommandResult run = Cli(
      "query --device cpu --input_path " + Quoted(Out()) +
      " --text 'a kitchen counter' --output_path " + Quoted(folder / "q.json") +
      TinySam3Flags() + " --keep_threshold 0 --detect_top_k 3");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json written = json::parse(std::ifstream(folder / "q_detections.json"));
  const json& detections = written.at("detections");
  const json& objects = written.at("objects");
  ASSERT_GE(objects.size(), 1u);
  ASSERT_LE(objects.size(), detections.size());
  std::vector<int> owner(detections.size(), -1);
  int num_points = 0;
  for (size_t o = 0; o < objects.size(); ++o) {
    std::set<std::string> keyframes;
    for (int d : objects[o].at("detections")) {
      ASSERT_EQ(owner.at(d), -1) << d;
      owner[d] = static_cast<int>(o);
      EXPECT_EQ(detections[d].at("object"), o);
      EXPECT_TRUE(keyframes.insert(detections[d].at("image_name")).second);
    }
    num_points += objects[o].at("num_points").get<int>();
  }
  EXPECT_EQ(std::count(owner.begin(), owner.end(), -1), 0);
  int detection_points = 0;
  for (const json& detection : detections) {
    detection_points += detection.at("num_points").get<int>();
  }
  EXPECT_EQ(num_points, detection_points);
  const std::string ply = ReadTextFile(folder / "q_detections.ply");
  EXPECT_NE(ply.find("element vertex " +
                     std::to_string(num_points + 8 * objects.size()) + "\n"),
            std::string::npos);
  ExpectOneLineError(
      Cli("query --device cpu --input_path " + Quoted(Out()) +
          " --text backpack" + TinySam3Flags() + " --merge_overlap 0"),
      "--merge_overlap");
}

// Nothing above the threshold is a result: an empty list, one line, exit 0.
TEST_F(QueryCommandTest, NothingKeptIsNotFoundAndExitsZero) {
  const std::string text = "a kitchen counter";
  const fs::path folder = testing::MakeTempDir("query_not_found");
  const testing::CommandResult run =
      Cli("query --device cpu --input_path " + Quoted(Out()) + " --text '" +
          text + "' --output_path " + Quoted(folder / "q.json") +
          TinySam3Flags() + " --keep_threshold 0.999");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json ranking = json::parse(std::ifstream(folder / "q.json"));
  const Sam3Detections expected =
      Sam3Detector(TinySam3())
          .Detect(ReadImage(ranking.at("matches")
                                .at(0)
                                .at("image_path")
                                .get<std::string>()),
                  text);
  for (float score : expected.scores) {
    ASSERT_LE(score * expected.presence, 0.999);
  }
  const json written = json::parse(std::ifstream(folder / "q_detections.json"));
  EXPECT_TRUE(written.at("detections").empty());
  EXPECT_NE(run.out.find("detect \"" + text + "\": not found"),
            std::string::npos)
      << run.out;
  EXPECT_TRUE(run.err.empty()) << run.err;
}

TEST_F(QueryCommandTest, BadSegmenterFilesAndMissingDepthAreRefused) {
  const fs::path folder = testing::MakeTempDir("query_bad_segmenter");
  const fs::path corrupt = folder / "sam3.pt";
  std::ofstream(corrupt) << "not a checkpoint";
  ExpectOneLineError(
      Cli("query --device cpu --input_path " + Quoted(Out()) +
          " --text backpack --segmenter_model_path " + Quoted(corrupt)),
      corrupt.string());
  // The tiny weights are not the released model's.
  ExpectOneLineError(
      Cli("query --device cpu --input_path " + Quoted(Out()) +
          " --text backpack --segmenter_model_path " +
          Quoted(TinySam3().model_path) + " --segmenter_model_config " +
          Quoted(testing::SourceDir() / "models/configs/sam3.json")),
      TinySam3().model_path.string());
  // A reconstruction whose keyframe geometry is gone has no depth to lift.
  const fs::path copy = folder / "out";
  fs::copy(Out(), copy, fs::copy_options::recursive);
  fs::remove(copy / "cache/keyframes.json");
  ExpectOneLineError(Cli("query --device cpu --input_path " + Quoted(copy) +
                         " --text backpack" + TinySam3Flags()),
                     "keyframes.json");
}

}  // namespace
}  // namespace vggt_slam
