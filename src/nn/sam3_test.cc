// The public SAM 3 detector against tests/fixtures/sam3 (README): the image
// transform of two real frames (decoded pixels stored in the fixture), the
// detections for their text prompts from the safetensors and the
// torch.save checkpoint, and the refusals of wrong-model, renamed and
// corrupt checkpoints.
#include "vggt_slam/nn/sam3.h"

#include <gtest/gtest.h>
#include <torch/serialize.h>
#include <torch/version.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/fixture_tensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// libtorch >= 2 resizes 8-bit images with the reference's own kernel and
// has fused attention; 1.13 uses Pillow's resize and an explicit softmax
// (kept in bf16 at bf16).
constexpr bool kLibtorch2 = TORCH_VERSION_MAJOR >= 2;

std::filesystem::path Sam3Fixture(const std::string& name) {
  return testing::RepoFixture("sam3", name);
}

const TensorSource& Io() {
  static const testing::FixtureTensors io(
      Sam3Fixture("sam3_tiny.io.safetensors"));
  return io;
}

Sam3Options TinyOptions(const std::filesystem::path& weights) {
  Sam3Options options;
  options.model_path = weights;
  options.model_config =
      testing::SourceDir() / "models/configs/sam3-tiny-test.json";
  options.device = ComputeDevice::kCpu;
  return options;
}

// Max |a - b| of the values against a stored F32 tensor of the same size.
double MaxAbsDiff(const float* values, size_t count, const std::string& name) {
  const TensorView& view = Io().Get(name);
  EXPECT_EQ(view.num_bytes, count * sizeof(float)) << name;
  const auto* expected = reinterpret_cast<const float*>(view.data);
  double error = 0;
  for (size_t i = 0; i < count && i * 4 < view.num_bytes; ++i) {
    error = std::max(error, std::abs(double{values[i]} - expected[i]));
  }
  return error;
}

ImageU8 Frame(int i) {
  const TensorView& view = Io().Get("frame" + std::to_string(i) + ".rgb_u8");
  ImageU8 image(
      static_cast<int>(view.shape[1]), static_cast<int>(view.shape[0]), 3);
  std::memcpy(image.pixels.data(), view.data, view.num_bytes);
  return image;
}

std::string Prompt(int i) {
  std::ifstream in(Sam3Fixture("prompts.json"));
  return nlohmann::json::parse(in)[i]["text"];
}

std::string ErrorOf(const Sam3Options& options) {
  try {
    Sam3Detector detector(options);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(Sam3PreprocessTest, MatchesTheOfficialTransform) {
  for (int i = 0; i < 2; ++i) {
    const ImageBatch batch = Sam3Preprocess({Frame(i)}, 168);
    ASSERT_EQ(batch.num_images, 1);
    const std::string key = "frame" + std::to_string(i) + ".input";
    const double error =
        MaxAbsDiff(batch.pixels.data(), batch.pixels.size(), key);
    std::cout << "  " << key << " max abs error = " << error << "\n";
    // README: 1.2e-7 (the same uint8 kernel); on libtorch 1.13 Pillow's
    // resize, one 8-bit level (2 / 255) off in a few values.
    EXPECT_LE(error, kLibtorch2 ? 1e-6 : 2.0 / 255 + 1e-6);
  }
  EXPECT_THROW(Sam3Preprocess({}, 168), InputError);
}

class Sam3DetectorTest : public ::testing::TestWithParam<std::string> {};

struct Errors {
  double masks, boxes, scores, presence;
};

// Max errors of one image's detections against Sam3Processor's outputs.
Errors Compare(const Sam3Detections& d, const std::string& p) {
  EXPECT_EQ(d.num_instances, 8);
  EXPECT_EQ(d.mask_height, 48);
  EXPECT_EQ(d.mask_width, 48);
  Errors e;
  e.masks =
      MaxAbsDiff(d.mask_logits.data(), d.mask_logits.size(), p + "pred_masks");
  e.boxes = MaxAbsDiff(d.boxes[0].data(), 4 * d.boxes.size(), p + "pred_boxes");
  std::vector<float> joint;
  for (const float s : d.scores) joint.push_back(s * d.presence);
  e.scores = MaxAbsDiff(joint.data(), joint.size(), p + "processor.scores");
  const float logit =
      *reinterpret_cast<const float*>(Io().Get(p + "presence_logit").data);
  e.presence = std::abs(d.presence - 1 / (1 + std::exp(-double{logit})));
  std::cout << "  " << p << " masks " << e.masks << ", boxes " << e.boxes
            << ", scores " << e.scores << ", presence " << e.presence << "\n";
  return e;
}

std::vector<float> Floats(const std::string& name) {
  const TensorView& view = Io().Get(name);
  const auto* data = reinterpret_cast<const float*>(view.data);
  return std::vector<float>(data, data + view.num_bytes / sizeof(float));
}

// From the reference's transformed image and our tokens of the prompt, and
// from decoded pixels and text, to Sam3Processor's outputs.
TEST_P(Sam3DetectorTest, DetectionsMatchTheReference) {
  const Sam3Detector detector(TinyOptions(Sam3Fixture(GetParam())));
  EXPECT_EQ(detector.Summary(), "sam3-tiny-test, cpu, fp32");
  for (int i = 0; i < 2; ++i) {
    const std::string p = "frame" + std::to_string(i) + ".";
    const std::vector<int64_t> tokens =
        detector.tokenizer().Tokenize(Prompt(i));
    const TensorView& expected = Io().Get(p + "text.tokens");
    ASSERT_EQ(tokens.size() * sizeof(int64_t), expected.num_bytes);
    EXPECT_EQ(std::memcmp(tokens.data(), expected.data, expected.num_bytes), 0);
    ImageBatch input;
    input.num_images = 1;
    input.height = input.width = 168;
    input.pixels = Floats(p + "input");
    // README: measured <= 7.8e-6 (masks), <= 1.5e-7 (boxes, scores).
    const Errors exact = Compare(detector.DetectPreprocessed(input, tokens), p);
    EXPECT_LT(exact.masks, 3e-5);
    EXPECT_LT(exact.boxes, 1e-6);
    EXPECT_LT(exact.scores, 1e-6);
    EXPECT_LT(exact.presence, 1e-6);
    // With libtorch 1.13's Pillow resize, a few one-level pixel differences
    // move the random tiny network's outputs (README).
    const Errors raw = Compare(detector.Detect(Frame(i), Prompt(i)), p);
    const double scale = kLibtorch2 ? 1 : 1000;
    EXPECT_LT(raw.masks, 3e-5 * scale);
    EXPECT_LT(raw.boxes, 1e-6 * scale);
    EXPECT_LT(raw.scores, 1e-6 * scale);
    EXPECT_LT(raw.presence, 1e-6 * scale);
  }
}

INSTANTIATE_TEST_SUITE_P(Checkpoints,
                         Sam3DetectorTest,
                         ::testing::Values("sam3_tiny.weights.safetensors",
                                           "sam3_tiny.weights.pt"),
                         [](const auto& info) {
                           std::string name = info.param;
                           return name.substr(name.rfind('.') + 1);
                         });

// Writes the tiny weights with every tensor passed through `edit`.
std::filesystem::path Rewrite(const std::string& file_name,
                              const std::function<void(NamedTensor*)>& edit) {
  const auto weights =
      SafetensorsFile::Open(Sam3Fixture("sam3_tiny.weights.safetensors"));
  std::vector<NamedTensor> tensors;
  for (const std::string& name : weights->names()) {
    const TensorView& view = weights->Get(name);
    NamedTensor t{name, view.dtype, view.shape, {}};
    t.bytes.assign(view.data, view.data + view.num_bytes);
    edit(&t);
    tensors.push_back(std::move(t));
  }
  const auto path = testing::MakeTempDir("sam3") / file_name;
  WriteSafetensors(path, tensors);
  return path;
}

TEST(Sam3DetectorTest, IgnoresTrackerEntriesAndRefusesBadFilesInOneLine) {
  // sam3.pt also holds the video tracker; only "detector." entries count.
  const auto tracker = Rewrite("tracker.safetensors", [](NamedTensor* t) {
    if (t->name == "detector.transformer.decoder.norm.bias") {
      t->name = "tracker.norm.bias";
    }
  });
  std::string error = ErrorOf(TinyOptions(tracker));
  EXPECT_NE(error.find("1 missing (detector.transformer.decoder.norm.bias)"),
            std::string::npos)
      << error;
  // The tiny checkpoint under the released config: wrong shapes.
  Sam3Options options =
      TinyOptions(Sam3Fixture("sam3_tiny.weights.safetensors"));
  options.model_config = testing::SourceDir() / "models/configs/sam3.json";
  error = ErrorOf(options);
  EXPECT_NE(error.find("does not match the model config 'sam3'"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("with the wrong shape"), std::string::npos) << error;
  // A truncated .pt.
  std::ifstream in(Sam3Fixture("sam3_tiny.weights.pt"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const auto cut = testing::MakeTempDir("sam3") / "cut.pt";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  const std::string cut_error = ErrorOf(TinyOptions(cut));
  EXPECT_NE(cut_error.find(cut.string()), std::string::npos) << cut_error;
  for (const std::string& message :
       {ErrorOf(TinyOptions(tracker)), error, cut_error}) {
    EXPECT_FALSE(message.empty());
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
  const std::string none = ErrorOf(TinyOptions({}));
  EXPECT_NE(none.find("download_sam3.sh"), std::string::npos) << none;
}

// The released sam3.pt also holds complex64 RoPE tables (freqs_cis, which
// torch.save writes as torch.ComplexFloatStorage) beside the parameters:
// the file opens, the tables are skipped and recomputed.
TEST(Sam3DetectorTest, CheckpointWithComplexRopeTablesGivesTheSameDetections) {
  const auto weights =
      SafetensorsFile::Open(Sam3Fixture("sam3_tiny.weights.safetensors"));
  c10::Dict<std::string, at::Tensor> model;
  for (const std::string& name : weights->names()) {
    const TensorView& view = weights->Get(name);
    ASSERT_EQ(view.dtype, DType::kBF16) << name;
    model.insert(name,
                 at::from_blob(const_cast<std::byte*>(view.data),
                               view.shape,
                               at::TensorOptions().dtype(at::kBFloat16))
                     .clone());
  }
  model.insert(
      "detector.backbone.vision_backbone.trunk.blocks.0.attn.freqs_cis",
      at::polar(at::ones({36, 4}), at::linspace(0, 3, 144).view({36, 4})));
  ASSERT_TRUE(
      model
          .at("detector.backbone.vision_backbone.trunk.blocks.0.attn.freqs_cis")
          .is_complex());
  c10::impl::GenericDict checkpoint(c10::StringType::get(),
                                    c10::AnyType::get());
  checkpoint.insert("model", model);
  const std::vector<char> bytes = torch::pickle_save(checkpoint);
  const auto path = testing::MakeTempDir("sam3") / "with_rope.pt";
  std::ofstream(path, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));

  const ImageU8 image = Frame(1);
  const Sam3Detections expected =
      Sam3Detector(TinyOptions(Sam3Fixture("sam3_tiny.weights.safetensors")))
          .Detect(image, "kettle");
  const Sam3Detections got =
      Sam3Detector(TinyOptions(path)).Detect(image, "kettle");
  EXPECT_EQ(got.scores, expected.scores);
  EXPECT_EQ(got.presence, expected.presence);
  EXPECT_EQ(got.mask_logits, expected.mask_logits);
}

// bf16 matmuls and convolutions (norms and residuals float32) run through
// every stage and stay near float32 (measured on the random tiny network:
// masks 0.086, scores 0.0027, presence 6.4e-5; libtorch 1.13: 0.43, 0.0050,
// 0.0020).
TEST(Sam3DetectorTest, RunsInBf16) {
  Sam3Options options =
      TinyOptions(Sam3Fixture("sam3_tiny.weights.safetensors"));
  const Sam3Detections fp32 = Sam3Detector(options).Detect(Frame(0), Prompt(0));
  options.precision = Precision::kBf16;
  const Sam3Detector detector(options);
  EXPECT_EQ(detector.Summary(), "sam3-tiny-test, cpu, bf16");
  const Sam3Detections bf16 = detector.Detect(Frame(0), Prompt(0));
  ASSERT_EQ(bf16.mask_logits.size(), fp32.mask_logits.size());
  double masks = 0, scores = 0;
  for (size_t i = 0; i < fp32.mask_logits.size(); ++i) {
    ASSERT_TRUE(std::isfinite(bf16.mask_logits[i]));
    masks = std::max(
        masks, std::abs(double{bf16.mask_logits[i]} - fp32.mask_logits[i]));
  }
  for (size_t i = 0; i < fp32.scores.size(); ++i) {
    scores =
        std::max(scores, std::abs(double{bf16.scores[i]} - fp32.scores[i]));
  }
  std::cout << "  bf16 vs fp32: masks " << masks << ", scores " << scores
            << ", presence " << std::abs(bf16.presence - fp32.presence) << "\n";
  EXPECT_LT(scores, kLibtorch2 ? 0.01 : 0.02);
  EXPECT_LT(std::abs(bf16.presence - fp32.presence), kLibtorch2 ? 1e-3 : 0.01);
  EXPECT_LT(masks, kLibtorch2 ? 0.3 : 1.5);
}

TEST(Sam3DetectorTest, RefusesInputsOfTheWrongShape) {
  const Sam3Detector detector(
      TinyOptions(Sam3Fixture("sam3_tiny.weights.safetensors")));
  const ImageBatch input = Sam3Preprocess({Frame(0)}, 96);
  EXPECT_THROW(detector.DetectPreprocessed(input, std::vector<int64_t>(32, 0)),
               InputError);
  const ImageBatch ok = Sam3Preprocess({Frame(0)}, 168);
  EXPECT_THROW(detector.DetectPreprocessed(ok, std::vector<int64_t>(31, 0)),
               InputError);
  EXPECT_THROW(detector.DetectPreprocessed(ok, std::vector<int64_t>(32, 49408)),
               InputError);
}

}  // namespace
}  // namespace vggt_slam
