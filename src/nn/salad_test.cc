// The public SALAD interface against fixture (c) of ../shared/fixtures/salad:
// the reference eval.input_transform (Pillow 9.4 BILINEAR resize to 224 x 224,
// ToTensor, ImageNet normalisation) on three PNGs, and the whole VPRModel on
// them, from each of the three checkpoint formats.
#include "vggt_slam/nn/salad.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

const char* const kImages[] = {
    "img0_320x240.png", "img1_150x100.png", "img2_400x300.png"};

std::filesystem::path SaladFixture(const std::string& name) {
  return testing::SharedPath("fixtures/salad/" + name);
}

const SafetensorsFile& Io() {
  static const auto io =
      SafetensorsFile::Open(SaladFixture("salad_vpr_tiny.io.safetensors"));
  return *io;
}

std::vector<ImageU8> FixtureImages() {
  std::vector<ImageU8> images;
  for (const char* name : kImages)
    images.push_back(ReadImage(SaladFixture(name)));
  return images;
}

// Max |a - b| over a stored F32 tensor, which must have `count` values.
double MaxAbsDiff(const std::vector<float>& values,
                  const std::string& name,
                  size_t offset = 0) {
  const TensorView& view = Io().Get(name);
  EXPECT_EQ(view.dtype, DType::kF32);
  const auto* expected = reinterpret_cast<const float*>(view.data) + offset;
  EXPECT_LE(offset + values.size(), view.num_bytes / sizeof(float)) << name;
  double error = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    error =
        std::max(error, std::abs(static_cast<double>(values[i]) - expected[i]));
  }
  return error;
}

SaladOptions TinyOptions(const std::string& weights) {
  SaladOptions options;
  options.model_path = SaladFixture(weights);
  options.model_config =
      testing::SourceDir() / "models/configs/salad-tiny-test.json";
  options.device = ComputeDevice::kCpu;
  options.batch_size = 2;  // exercises a partial last batch
  return options;
}

TEST(SaladPreprocessTest, ResizeIsBitExactWithPillowBilinear) {
  const std::vector<ImageU8> images = FixtureImages();
  for (int i = 0; i < 3; ++i) {
    // 320x240 and 400x300 are downscaled (antialiased), 150x100 upscaled.
    const ImageU8 resized =
        ResizePillow(images[i], 224, 224, PillowFilter::kBilinear);
    const TensorView& view =
        Io().Get("image" + std::to_string(i) + ".resized224_uint8_hwc");
    ASSERT_EQ(view.shape, (std::vector<int64_t>{224, 224, 3}));
    ASSERT_EQ(resized.pixels.size(), view.num_bytes);
    int64_t mismatches = 0;
    for (size_t k = 0; k < view.num_bytes; ++k) {
      mismatches += resized.pixels[k] != static_cast<uint8_t>(view.data[k]);
    }
    EXPECT_EQ(mismatches, 0) << kImages[i];
  }
}

TEST(SaladPreprocessTest, NormalisedInputMatchesReference) {
  const ImageBatch batch = SaladPreprocess(FixtureImages(), 224, 224);
  ASSERT_EQ(batch.num_images, 3);
  ASSERT_EQ(batch.height, 224);
  ASSERT_EQ(batch.width, 224);
  const double error224 = MaxAbsDiff(batch.pixels, "input224");
  EXPECT_LE(error224, 1e-6);  // README: 1e-6
  const ImageBatch batch322 = SaladPreprocess(FixtureImages(), 322, 322);
  EXPECT_LE(MaxAbsDiff(batch322.pixels, "input322"), 1e-6);
  std::cout << "  input224 max abs error = " << error224 << "\n";
}

TEST(SaladPreprocessTest, ConvertsLikePillowConvertRgb) {
  // Alpha is dropped (not composited onto white) and gray replicated.
  ImageU8 rgba(1, 1, 4);
  rgba.pixels = {200, 100, 50, 0};
  ImageU8 rgb(1, 1, 3);
  rgb.pixels = {200, 100, 50};
  EXPECT_EQ(SaladPreprocess({rgba}, 14, 14).pixels,
            SaladPreprocess({rgb}, 14, 14).pixels);
  ImageU8 gray_alpha(1, 1, 2);
  gray_alpha.pixels = {77, 3};
  ImageU8 gray3(1, 1, 3, 77);
  EXPECT_EQ(SaladPreprocess({gray_alpha}, 14, 14).pixels,
            SaladPreprocess({gray3}, 14, 14).pixels);
  EXPECT_THROW(SaladPreprocess({}, 224, 224), InputError);
  EXPECT_THROW(SaladPreprocess({ImageU8()}, 224, 224), InputError);
}

class SaladPredictorTest : public ::testing::TestWithParam<std::string> {};

TEST_P(SaladPredictorTest, DescriptorsFromImagesMatchReference) {
  const SaladPredictor predictor(TinyOptions(GetParam()));
  EXPECT_EQ(predictor.dimension(), 152);
  EXPECT_EQ(predictor.Summary(), "salad-tiny-test, cpu, fp32");
  const SaladDescriptors descriptors = predictor.Describe(FixtureImages());
  ASSERT_EQ(descriptors.size(), 3u);
  double error = 0;
  for (size_t i = 0; i < 3; ++i) {
    ASSERT_EQ(descriptors[i].size(), 152u);
    error = std::max(error, MaxAbsDiff(descriptors[i], "descriptors", i * 152));
  }
  EXPECT_LT(error, 1e-6) << GetParam();  // README: 1e-6
  std::cout << "  " << GetParam() << " descriptors max abs error = " << error
            << "\n";
  // The 3 x 3 L2 distance matrix.
  std::vector<float> distances;
  for (const auto& a : descriptors) {
    for (const auto& b : descriptors) {
      double sum = 0;
      for (size_t k = 0; k < a.size(); ++k)
        sum += (a[k] - b[k]) * (a[k] - b[k]);
      distances.push_back(static_cast<float>(std::sqrt(sum)));
    }
  }
  EXPECT_LT(MaxAbsDiff(distances, "pairwise_l2"), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Checkpoints,
                         SaladPredictorTest,
                         ::testing::Values("salad_vpr_tiny.weights.safetensors",
                                           "salad_vpr_tiny.ckpt",
                                           "salad_vpr_tiny.pt"),
                         [](const auto& info) {
                           std::string name = info.param;
                           return name.substr(name.rfind('.') + 1);
                         });

TEST(SaladPredictorTest, RejectsBadInputs) {
  SaladOptions options = TinyOptions("salad_vpr_tiny.pt");
  options.model_path.clear();
  EXPECT_THROW(SaladPredictor{options}, InputError);
  options.model_path = SaladFixture("no_such_file.ckpt");
  EXPECT_THROW(SaladPredictor{options}, InputError);
  options = TinyOptions("salad_vpr_tiny.pt");
  options.batch_size = 0;
  EXPECT_THROW(SaladPredictor{options}, InputError);
  // The default (released) config does not fit the tiny weights.
  options = TinyOptions("salad_vpr_tiny.pt");
  options.model_config.clear();
  EXPECT_THROW(SaladPredictor{options}, InputError);
  const SaladPredictor predictor(TinyOptions("salad_vpr_tiny.pt"));
  ImageBatch odd;
  odd.num_images = 1;
  odd.height = 30;
  odd.width = 28;
  odd.pixels.assign(odd.FrameSize(), 0.0f);
  EXPECT_THROW(predictor.DescribePreprocessed(odd), InputError);
}

}  // namespace
}  // namespace vggt_slam
