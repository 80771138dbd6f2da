// The public PE-Core encoder against tests/fixtures/pe_core (README): the
// image transform and image embeddings of three real frames (decoded pixels
// stored in the fixture), text embeddings of the fixture texts, from the
// safetensors and the torch.save checkpoint; model ids; and the refusals of
// wrong-model, renamed and corrupt checkpoints.
#include "vggt_slam/nn/pe_core.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/fixture_tensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

std::filesystem::path PeFixture(const std::string& name) {
  return testing::RepoFixture("pe_core", name);
}

const TensorSource& Io() {
  static const testing::FixtureTensors io(
      PeFixture("pe_core_tiny.io.safetensors"));
  return io;
}

PeCoreOptions TinyOptions(const std::filesystem::path& weights) {
  PeCoreOptions options;
  options.model_path = weights;
  options.model_config =
      testing::SourceDir() / "models/configs/pe-core-tiny-test.json";
  options.device = ComputeDevice::kCpu;
  options.batch_size = 2;  // exercises a partial last batch
  return options;
}

// Max |a - b| of the rows against a stored F32 tensor of the same size.
double MaxAbsDiff(const std::vector<float>& values, const std::string& name) {
  const TensorView& view = Io().Get(name);
  EXPECT_EQ(view.num_bytes, values.size() * sizeof(float)) << name;
  const auto* expected = reinterpret_cast<const float*>(view.data);
  double error = 0;
  for (size_t i = 0; i < values.size() && i * 4 < view.num_bytes; ++i) {
    error = std::max(error, std::abs(double{values[i]} - expected[i]));
  }
  return error;
}

std::vector<float> Flatten(const PeCoreEmbeddings& rows) {
  std::vector<float> flat;
  for (const auto& row : rows) flat.insert(flat.end(), row.begin(), row.end());
  return flat;
}

std::vector<ImageU8> Frames() {
  std::vector<ImageU8> frames;
  for (int i = 0; i < 3; ++i) {
    const TensorView& view = Io().Get("frame" + std::to_string(i) + ".rgb_u8");
    ImageU8 image(
        static_cast<int>(view.shape[1]), static_cast<int>(view.shape[0]), 3);
    std::memcpy(image.pixels.data(), view.data, view.num_bytes);
    frames.push_back(std::move(image));
  }
  return frames;
}

std::vector<std::string> Texts() {
  std::ifstream in(PeFixture("tokens.json"));
  const nlohmann::json fixture = nlohmann::json::parse(in);
  std::vector<std::string> texts;
  for (const auto& c : fixture["cases"]) {
    texts.push_back(c["text"]);
  }
  return texts;
}

std::string ErrorOf(const PeCoreOptions& options) {
  try {
    PeCoreEncoder encoder(options);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

// Writes the tiny weights with every tensor passed through `edit` (which
// may rename it or change its bytes).
std::filesystem::path Rewrite(const std::string& file_name,
                              const std::function<void(NamedTensor*)>& edit) {
  const auto weights =
      SafetensorsFile::Open(PeFixture("pe_core_tiny.weights.safetensors"));
  std::vector<NamedTensor> tensors;
  for (const std::string& name : weights->names()) {
    const TensorView& view = weights->Get(name);
    NamedTensor t{name, view.dtype, view.shape, {}};
    t.bytes.assign(view.data, view.data + view.num_bytes);
    edit(&t);
    tensors.push_back(std::move(t));
  }
  const auto path = testing::MakeTempDir("pe_core") / file_name;
  WriteSafetensors(path, tensors);
  return path;
}

TEST(PeCorePreprocessTest, MatchesTheOfficialTransform) {
  const ImageBatch batch = PeCorePreprocess(Frames(), 96);
  ASSERT_EQ(batch.num_images, 3);
  const double error = MaxAbsDiff(batch.pixels, "images.input");
  std::cout << "  images.input max abs error = " << error << "\n";
  EXPECT_LE(error, 1e-6);  // README: 0 (Pillow-exact resize)
  EXPECT_THROW(PeCorePreprocess({}, 96), InputError);
}

class PeCoreEncoderTest : public ::testing::TestWithParam<std::string> {};

TEST_P(PeCoreEncoderTest, EmbeddingsMatchTheReference) {
  const PeCoreEncoder encoder(TinyOptions(PeFixture(GetParam())));
  EXPECT_EQ(encoder.EmbeddingDim(), 32);
  EXPECT_EQ(encoder.Summary(), "pe-core-tiny-test, cpu, fp32");
  const PeCoreEmbeddings images = encoder.EmbedImages(Frames());
  ASSERT_EQ(images.size(), 3u);
  const double image_error = MaxAbsDiff(Flatten(images), "images.embeddings");
  const PeCoreEmbeddings texts = encoder.EmbedTexts(Texts());
  ASSERT_EQ(texts.size(), Texts().size());
  const double text_error = MaxAbsDiff(Flatten(texts), "text.embeddings");
  std::cout << "  " << GetParam()
            << ": image embeddings max abs error = " << image_error << ", text "
            << text_error << "\n";
  EXPECT_LT(image_error, 1e-6);  // README: measured <= 2.0e-7
  EXPECT_LT(text_error, 1e-6);
  for (const auto& row : images) {
    double norm = 0;
    for (const float v : row) norm += double{v} * v;
    EXPECT_NEAR(norm, 1.0, 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(Checkpoints,
                         PeCoreEncoderTest,
                         ::testing::Values("pe_core_tiny.weights.safetensors",
                                           "pe_core_tiny.weights.pt"),
                         [](const auto& info) {
                           std::string name = info.param;
                           return name.substr(name.rfind('.') + 1);
                         });

TEST(PeCoreEncoderTest, ModelIdIgnoresFormatAndTowersButNotWeights) {
  PeCoreOptions options =
      TinyOptions(PeFixture("pe_core_tiny.weights.safetensors"));
  const PeCoreEncoder both(options);
  EXPECT_EQ(both.ModelId().rfind("pe-core-tiny-test@", 0), 0u);
  EXPECT_EQ(both.ModelId().size(),
            std::string("pe-core-tiny-test@").size() + 16);
  options.towers = PeCoreTowers::kText;
  const PeCoreEncoder text(options);
  EXPECT_EQ(text.ModelId(), both.ModelId());
  EXPECT_THROW(text.EmbedImages(Frames()), InputError);
  EXPECT_EQ(Flatten(text.EmbedTexts({"a backpack"})),
            Flatten(both.EmbedTexts({"a backpack"})));
  options.towers = PeCoreTowers::kVision;
  EXPECT_THROW(PeCoreEncoder(options).EmbedTexts({"a"}), InputError);
  options = TinyOptions(PeFixture("pe_core_tiny.weights.pt"));
  EXPECT_EQ(PeCoreEncoder(options).ModelId(), both.ModelId());
  // Other weights: one bit of logit_scale flipped.
  const auto other = Rewrite("other.safetensors", [](NamedTensor* t) {
    if (t->name == "logit_scale") t->bytes[1] ^= std::byte{0x40};
  });
  EXPECT_NE(PeCoreEncoder(TinyOptions(other)).ModelId(), both.ModelId());
}

TEST(PeCoreEncoderTest, UnwrapsOfficialPrefixes) {
  const auto path = Rewrite("prefixed.safetensors", [](NamedTensor* t) {
    t->name = "weights.module." + t->name;
  });
  const PeCoreEncoder encoder(TinyOptions(path));
  EXPECT_LT(
      MaxAbsDiff(Flatten(encoder.EmbedImages(Frames())), "images.embeddings"),
      1e-6);
}

TEST(PeCoreEncoderTest, RefusesWrongModelsAndCorruptFilesInOneLine) {
  // Missing and unexpected keys.
  const auto missing = Rewrite("missing.safetensors", [](NamedTensor* t) {
    if (t->name == "visual.proj") t->name = "visual.projection";
  });
  std::string error = ErrorOf(TinyOptions(missing));
  EXPECT_NE(error.find(missing.string()), std::string::npos) << error;
  EXPECT_NE(error.find("1 missing (visual.proj)"), std::string::npos) << error;
  EXPECT_NE(error.find("1 unexpected (visual.projection)"), std::string::npos);
  // The tiny checkpoint under the B16 config: wrong shapes.
  PeCoreOptions options =
      TinyOptions(PeFixture("pe_core_tiny.weights.safetensors"));
  options.model_config =
      testing::SourceDir() / "models/configs/pe-core-b16-224.json";
  error = ErrorOf(options);
  EXPECT_NE(error.find("does not match the model config 'pe-core-b16-224'"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("with the wrong shape"), std::string::npos) << error;
  // A truncated .pt.
  std::ifstream in(PeFixture("pe_core_tiny.weights.pt"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const auto cut = testing::MakeTempDir("pe_core") / "cut.pt";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  error = ErrorOf(TinyOptions(cut));
  EXPECT_NE(error.find(cut.string()), std::string::npos) << error;
  for (const std::string& message :
       {ErrorOf(TinyOptions(missing)), ErrorOf(options), error}) {
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
  EXPECT_NE(ErrorOf(TinyOptions("/nonexistent.pt")).find("/nonexistent.pt"),
            std::string::npos);
  options = TinyOptions(PeFixture("pe_core_tiny.weights.pt"));
  options.batch_size = 0;
  EXPECT_NE(ErrorOf(options).find("batch_size must be >= 1 (got 0)"),
            std::string::npos);
}

}  // namespace
}  // namespace vggt_slam
