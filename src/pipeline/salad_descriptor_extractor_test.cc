// The SALAD adapter on the fixture images of ../shared/fixtures/salad: the
// rows must be the reference model's descriptors (README tolerance 1e-6).
#include "vggt_slam/pipeline/salad_descriptor_extractor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

std::filesystem::path SaladFixture(const std::string& name) {
  return testing::SharedPath("fixtures/salad/" + name);
}

SaladOptions TinyOptions() {
  SaladOptions options;
  options.model_path = SaladFixture("salad_vpr_tiny.pt");
  options.model_config =
      testing::SourceDir() / "models/configs/salad-tiny-test.json";
  options.device = ComputeDevice::kCpu;
  return options;
}

TEST(SaladDescriptorExtractorTest, RowsAreTheReferenceDescriptors) {
  // The fixture descriptors are of the images as stored.
  SaladDescriptorExtractor extractor(TinyOptions(), SaladInput::kOriginal);
  EXPECT_EQ(extractor.dimension(), 152);
  EXPECT_EQ(extractor.Describe(), "SALAD salad-tiny-test, cpu, fp32");
  const char* const names[] = {
      "img0_320x240.png", "img1_150x100.png", "img2_400x300.png"};
  std::vector<KeyframeImage> keyframes(3);
  std::vector<const KeyframeImage*> frames;
  for (int i = 0; i < 3; ++i) {
    keyframes[i].keyframe_index = i;
    keyframes[i].image_name = names[i];
    keyframes[i].image = ReadImage(SaladFixture(names[i]));
    frames.push_back(&keyframes[i]);
  }
  // In reverse order: row i belongs to frames[i].
  std::reverse(frames.begin(), frames.end());
  const DescriptorMatrix rows = extractor.Extract(frames);
  ASSERT_EQ(rows.rows(), 3);
  ASSERT_EQ(rows.cols(), 152);
  const auto io =
      SafetensorsFile::Open(SaladFixture("salad_vpr_tiny.io.safetensors"));
  const auto* expected =
      reinterpret_cast<const float*>(io->Get("descriptors").data);
  double error = 0;
  for (int r = 0; r < 3; ++r) {
    const int image = 2 - r;
    for (int k = 0; k < 152; ++k) {
      error = std::max(error,
                       std::abs(static_cast<double>(rows(r, k)) -
                                expected[image * 152 + k]));
    }
  }
  EXPECT_LT(error, 1e-6);
  EXPECT_EQ(extractor.Extract({}).rows(), 0);
  KeyframeImage empty;
  EXPECT_THROW(extractor.Extract({&empty}), InputError);
}

// A portrait image: the VGGT crop (518 x 518 of the 518 x 1036 resize) loses
// the top and bottom quarters, so by default the descriptor is that of the
// crop, and differs from the whole image's.
TEST(SaladDescriptorExtractorTest, DefaultDescribesTheVggtCropOfAPortrait) {
  ImageU8 portrait(120, 240, 3);
  for (int y = 0; y < portrait.height; ++y) {
    for (int x = 0; x < portrait.width; ++x) {
      // Distinct top and bottom quarters (cropped away) and a middle pattern.
      const bool outer = y < 60 || y >= 180;
      portrait.at(x, y, 0) = outer ? 250 : static_cast<uint8_t>(2 * x);
      portrait.at(x, y, 1) = outer ? 10 : static_cast<uint8_t>(y);
      portrait.at(x, y, 2) = static_cast<uint8_t>((x * y) % 256);
    }
  }
  KeyframeImage frame;
  frame.image = portrait;
  const ImageU8 crop = PreprocessImageU8(portrait);
  ASSERT_EQ(crop.width, 518);
  ASSERT_EQ(crop.height, 518);
  const SaladPredictor direct(TinyOptions());
  const std::vector<float> of_crop = direct.Describe({crop})[0];
  const std::vector<float> of_whole = direct.Describe({portrait})[0];
  auto distance = [](const DescriptorMatrix& row, const std::vector<float>& d) {
    double sum = 0;
    for (size_t k = 0; k < d.size(); ++k) {
      sum += (row(0, k) - d[k]) * (row(0, k) - d[k]);
    }
    return std::sqrt(sum);
  };
  SaladDescriptorExtractor released(TinyOptions());
  const DescriptorMatrix row = released.Extract({&frame});
  EXPECT_LT(distance(row, of_crop), 1e-6);
  EXPECT_GT(distance(row, of_whole), 1e-3);
  SaladDescriptorExtractor original(TinyOptions(), SaladInput::kOriginal);
  EXPECT_LT(distance(original.Extract({&frame}), of_whole), 1e-6);
}

TEST(SaladDescriptorExtractorTest, InputNamesRoundTrip) {
  for (SaladInput input : {SaladInput::kVggtCrop, SaladInput::kOriginal}) {
    EXPECT_EQ(ParseSaladInput(SaladInputName(input)), input);
  }
  EXPECT_THROW(ParseSaladInput("crop"), InputError);
}

}  // namespace
}  // namespace vggt_slam
