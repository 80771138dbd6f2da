// The PE-Core adapter on the fixture frames of tests/fixtures/pe_core (rows
// must be the reference's image embeddings, README tolerance 1e-6), and the
// embeddings file: exact round trip, same bytes, one-line refusals.
#include "vggt_slam/pipeline/keyframe_embeddings.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/fixture_tensors.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

fs::path PeCoreFixture(const std::string& name) {
  return testing::RepoFixture("pe_core", name);
}

PeCoreOptions TinyOptions() {
  PeCoreOptions options;
  options.model_path = PeCoreFixture("pe_core_tiny.weights.safetensors");
  options.model_config =
      testing::SourceDir() / "models/configs/pe-core-tiny-test.json";
  options.device = ComputeDevice::kCpu;
  options.batch_size = 2;  // the three frames take two passes
  return options;
}

// Frame i of the fixture as decoded by the reference (H, W, 3 U8).
ImageU8 FixtureFrame(const TensorSource& io, int i) {
  const TensorView& view = io.Get("frame" + std::to_string(i) + ".rgb_u8");
  ImageU8 image(
      static_cast<int>(view.shape[1]), static_cast<int>(view.shape[0]), 3);
  std::memcpy(image.pixels.data(), view.data, view.num_bytes);
  return image;
}

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

TEST(KeyframeEmbedderTest, RowsAreTheReferenceImageEmbeddings) {
  const KeyframeEmbedder embedder(TinyOptions());
  EXPECT_EQ(embedder.dimension(), 32);
  EXPECT_EQ(embedder.ConfigName(), "pe-core-tiny-test");
  EXPECT_EQ(embedder.ModelId().rfind("pe-core-tiny-test@", 0), 0u);
  EXPECT_EQ(embedder.Describe(), "PE-Core pe-core-tiny-test, cpu, fp32");
  const auto io = std::make_shared<testing::FixtureTensors>(
      PeCoreFixture("pe_core_tiny.io.safetensors"));
  std::vector<KeyframeImage> keyframes(3);
  std::vector<const KeyframeImage*> frames;
  for (int i = 0; i < 3; ++i) {
    keyframes[i].keyframe_index = i;
    keyframes[i].image = FixtureFrame(*io, i);
    frames.push_back(&keyframes[i]);
  }
  // In reverse order: row r belongs to frames[r].
  std::reverse(frames.begin(), frames.end());
  const DescriptorMatrix rows = embedder.Embed(frames);
  ASSERT_EQ(rows.rows(), 3);
  ASSERT_EQ(rows.cols(), 32);
  const auto* expected =
      reinterpret_cast<const float*>(io->Get("images.embeddings").data);
  double error = 0.0;
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR(rows.row(r).norm(), 1.0f, 1e-6f);
    for (int k = 0; k < 32; ++k) {
      error = std::max<double>(
          error, std::abs(rows(r, k) - expected[(2 - r) * 32 + k]));
    }
  }
  EXPECT_LT(error, 1e-6);
  EXPECT_EQ(embedder.Embed({}).rows(), 0);
}

TEST(KeyframeEmbedderTest, FrameWithoutPixelsIsRefused) {
  const KeyframeEmbedder embedder(TinyOptions());
  KeyframeImage empty;
  empty.keyframe_index = 4;
  empty.image_name = "frame-4.png";
  EXPECT_EQ(testing::InputErrorOf([&] { embedder.Embed({&empty}); }),
            "keyframe 4 (frame-4.png) has no decoded image");
}

KeyframeEmbeddings HandEmbeddings() {
  KeyframeEmbeddings embeddings;
  embeddings.model_id = "pe-core-tiny-test@0123456789abcdef";
  embeddings.config_name = "pe-core-tiny-test";
  embeddings.model_path = "/models/tiny.safetensors";
  for (int k = 0; k < 3; ++k) {
    embeddings.keyframes.push_back({k,
                                    "frame-" + std::to_string(k) + ".png",
                                    "/data/frame-" + std::to_string(k) + ".png",
                                    k / 2,
                                    k % 2});
  }
  embeddings.embeddings = DescriptorMatrix::Random(3, 4);
  return embeddings;
}

TEST(KeyframeEmbeddingsFileTest, RoundTripsExactlyWithTheSameBytes) {
  const fs::path out = testing::MakeTempDir("keyframe_embeddings");
  const fs::path path = KeyframeEmbeddingsPath(out);
  EXPECT_EQ(path, out / "semantic" / "keyframe_embeddings.safetensors");
  const KeyframeEmbeddings written = HandEmbeddings();
  WriteKeyframeEmbeddings(path, written);
  const std::string bytes = Slurp(path);
  WriteKeyframeEmbeddings(path, written);
  EXPECT_EQ(Slurp(path), bytes);
  const KeyframeEmbeddings read = ReadKeyframeEmbeddings(path);
  EXPECT_EQ(read.model_id, written.model_id);
  EXPECT_EQ(read.config_name, "pe-core-tiny-test");
  EXPECT_EQ(read.model_path, "/models/tiny.safetensors");
  EXPECT_EQ(read.model_config, "");
  EXPECT_TRUE(read.embeddings == written.embeddings);
  ASSERT_EQ(read.keyframes.size(), 3u);
  EXPECT_EQ(read.keyframes[2].image_name, "frame-2.png");
  EXPECT_EQ(read.keyframes[2].image_path, "/data/frame-2.png");
  EXPECT_EQ(read.keyframes[2].submap, 1);
  EXPECT_EQ(read.keyframes[1].frame, 1);
}

TEST(KeyframeEmbeddingsFileTest, MissingOrForeignFilesAreRefused) {
  const fs::path out = testing::MakeTempDir("keyframe_embeddings_bad");
  const fs::path path = KeyframeEmbeddingsPath(out);
  EXPECT_EQ(testing::InputErrorOf([&] { ReadKeyframeEmbeddings(path); }),
            path.string() +
                " does not exist: the reconstruction has no keyframe "
                "embeddings (run reconstruct with --semantic_model_path)");
  fs::create_directories(path.parent_path());
  WriteSafetensors(path, {}, {{"semantic", R"({"format": "other/1"})"}});
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { ReadKeyframeEmbeddings(path); }),
      "is not a keyframe embeddings file (format is not "
      "vggt-slam-keyframe-embeddings/1)"));
}

}  // namespace
}  // namespace vggt_slam
