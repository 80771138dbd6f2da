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
  SaladDescriptorExtractor extractor(TinyOptions());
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

}  // namespace
}  // namespace vggt_slam
