// End-to-end test of `vggt-slam retrieve` on the three PNGs of
// ../shared/fixtures/salad with the tiny random-weight SALAD: the JSON must
// list every image with its neighbours sorted by distance, the distances must
// be the reference model's distance matrix and the descriptors its
// descriptors (README tolerances, 1e-6).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {

namespace fs = std::filesystem;
using testing::CliPath;
using testing::RunCommand;
using testing::SharedPath;

const char* const kImages[] = {
    "img0_320x240.png", "img1_150x100.png", "img2_400x300.png"};

const SafetensorsFile& Io() {
  static const auto io = SafetensorsFile::Open(
      SharedPath("fixtures/salad/salad_vpr_tiny.io.safetensors"));
  return *io;
}

float Fixture(const std::string& name, size_t index) {
  return reinterpret_cast<const float*>(Io().Get(name).data)[index];
}

std::string Command(const std::string& weights, const std::string& extra) {
  return CliPath().string() + " retrieve --retrieval_model_path " +
         SharedPath("fixtures/salad/" + weights).string() +
         " --model_config models/configs/salad-tiny-test.json --image_path " +
         SharedPath("fixtures/salad").string() + " --device cpu" + extra;
}

TEST(RetrieveCommandTest, WritesNeighboursWithTheReferenceDistances) {
  const fs::path dir = testing::MakeTempDir("retrieve");
  const fs::path pairs = dir / "pairs.json";
  const fs::path descriptors = dir / "d.safetensors";
  const auto result =
      RunCommand(Command("salad_vpr_tiny.ckpt",
                         " --top_k 5 --output_path " + pairs.string() +
                             " --descriptors_path " + descriptors.string()));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::ifstream in(pairs);
  const nlohmann::json json = nlohmann::json::parse(in);
  ASSERT_EQ(json["images"],
            (nlohmann::json{kImages[0], kImages[1], kImages[2]}));
  ASSERT_EQ(json["neighbors"].size(), 3u);
  std::map<std::string, int> index;
  for (int i = 0; i < 3; ++i) index[kImages[i]] = i;
  double worst = 0;
  for (int q = 0; q < 3; ++q) {
    const nlohmann::json& entry = json["neighbors"][q];
    EXPECT_EQ(entry["query"], kImages[q]);
    // top_k 5 but only two other images.
    ASSERT_EQ(entry["matches"].size(), 2u);
    double previous = -1;
    for (const nlohmann::json& match : entry["matches"]) {
      const int other = index.at(match["image"].get<std::string>());
      EXPECT_NE(other, q);
      const double distance = match["distance"].get<double>();
      EXPECT_GE(distance, previous);
      previous = distance;
      worst = std::max(
          worst, std::abs(distance - Fixture("pairwise_l2", q * 3 + other)));
    }
  }
  EXPECT_LT(worst, 1e-6);
  std::cout << "  distance max abs error = " << worst << "\n";
  // Reference nearest neighbours: 0 <-> 2 (0.209), then 1's nearest is 0.
  EXPECT_EQ(json["neighbors"][0]["matches"][0]["image"], kImages[2]);
  EXPECT_EQ(json["neighbors"][1]["matches"][0]["image"], kImages[0]);

  const auto file = SafetensorsFile::Open(descriptors);
  const TensorView& view = file->Get("descriptors");
  ASSERT_EQ(view.shape, (std::vector<int64_t>{3, 152}));
  EXPECT_EQ(nlohmann::json::parse(file->metadata().at("images")),
            json["images"]);
  const auto* values = reinterpret_cast<const float*>(view.data);
  double descriptor_error = 0;
  for (size_t i = 0; i < 3 * 152; ++i) {
    descriptor_error = std::max(
        descriptor_error,
        std::abs(static_cast<double>(values[i]) - Fixture("descriptors", i)));
  }
  EXPECT_LT(descriptor_error, 1e-6);
}

TEST(RetrieveCommandTest, PrintsJsonWithoutOutputPathAndHonoursTopK) {
  const auto result = RunCommand(Command("salad_vpr_tiny.pt", " --top_k 1"));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const nlohmann::json json = nlohmann::json::parse(result.out);
  for (const nlohmann::json& entry : json["neighbors"]) {
    EXPECT_EQ(entry["matches"].size(), 1u);
  }
  EXPECT_EQ(json["neighbors"][2]["matches"][0]["image"], kImages[0]);
}

TEST(RetrieveCommandTest, ErrorsAreOneLineWithExitCodes) {
  // Missing required flag: usage error.
  EXPECT_EQ(
      RunCommand(CliPath().string() + " retrieve --image_path x").exit_code, 2);
  // Weights that do not fit the (default, released) config: failure.
  const std::string released =
      CliPath().string() + " retrieve --retrieval_model_path " +
      SharedPath("fixtures/salad/salad_vpr_tiny.pt").string() +
      " --image_path " + SharedPath("fixtures/salad").string();
  const auto result = RunCommand(released + " --device cpu");
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.err.find("salad-dinov2-b14"), std::string::npos)
      << result.err;
  EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1)
      << result.err;
  // --device cuda on a machine without a GPU: refused in one line.
  if (RunCommand("nvidia-smi -L").exit_code != 0) {
    std::string command = Command("salad_vpr_tiny.pt", "");
    command.replace(command.find("--device cpu"), 12, "--device cuda");
    const auto cuda = RunCommand(command);
    EXPECT_EQ(cuda.exit_code, 1);
    EXPECT_NE(cuda.err.find("--device cuda: "), std::string::npos) << cuda.err;
    EXPECT_EQ(std::count(cuda.err.begin(), cuda.err.end(), '\n'), 1)
        << cuda.err;
  }
}

}  // namespace
}  // namespace vggt_slam
