// Fixture (e) of ../shared/fixtures/vggt: the reference
// load_and_preprocess_images (Pillow 9.4 + torchvision) on five PNGs, in
// crop and pad mode. Bit-exact: the stored uint8 values u satisfy
// reference_float == float(u) / 255 exactly.
#include "vggt_slam/nn/preprocess.h"

#include <gtest/gtest.h>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

const char* const kImages[] = {"img_a_640x480.png",
                               "img_b_400x600.png",
                               "img_c_500x281.png",
                               "img_d_rgba_320x240.png",
                               "img_e_148x106.png"};

ImageU8 FixtureImage(int index) {
  return ReadImage(testing::SharedPath(std::string("fixtures/vggt/"
                                                   "preprocess_images/") +
                                       kImages[index]));
}

// Number of values that differ from the fixture's uint8 tensor `name`.
int64_t CountMismatches(const ImageBatch& batch, const std::string& name) {
  static const auto io = SafetensorsFile::Open(
      testing::SharedPath("fixtures/vggt/preprocess.io.safetensors"));
  const TensorView& view = io->Get(name);
  const std::vector<int64_t> shape = {
      batch.num_images, 3, batch.height, batch.width};
  EXPECT_EQ(view.shape, shape) << name;
  if (view.shape != shape) return -1;
  const auto* expected = reinterpret_cast<const uint8_t*>(view.data);
  int64_t mismatches = 0;
  for (size_t i = 0; i < batch.pixels.size(); ++i) {
    mismatches += batch.pixels[i] != static_cast<float>(expected[i]) / 255.0f;
  }
  return mismatches;
}

TEST(PreprocessTest, EverySingleImageIsBitExactInCropMode) {
  const char names[] = {'a', 'b', 'c', 'd', 'e'};
  for (int i = 0; i < 5; ++i) {
    const ImageBatch batch = PreprocessImages({FixtureImage(i)});
    EXPECT_EQ(
        CountMismatches(batch, std::string("crop.single.") + names[i] + ".u8"),
        0)
        << kImages[i];
  }
}

// The 8-bit crop (SALAD's input, METHOD.md §5) is the fixture's uint8 tensor
// itself, in HWC order.
TEST(PreprocessTest, EightBitCropIsTheFixturesUint8Image) {
  static const auto io = SafetensorsFile::Open(
      testing::SharedPath("fixtures/vggt/preprocess.io.safetensors"));
  const char names[] = {'a', 'b', 'c', 'd', 'e'};
  for (int i = 0; i < 5; ++i) {
    const ImageU8 rgb = PreprocessImageU8(FixtureImage(i));
    const TensorView& view =
        io->Get(std::string("crop.single.") + names[i] + ".u8");
    ASSERT_EQ(view.shape, (std::vector<int64_t>{1, 3, rgb.height, rgb.width}));
    ASSERT_EQ(rgb.channels, 3);
    const auto* expected = reinterpret_cast<const uint8_t*>(view.data);
    const size_t plane = static_cast<size_t>(rgb.height) * rgb.width;
    int64_t mismatches = 0;
    for (size_t p = 0; p < plane; ++p) {
      for (int c = 0; c < 3; ++c) {
        mismatches += rgb.pixels[p * 3 + c] != expected[c * plane + p];
      }
    }
    EXPECT_EQ(mismatches, 0) << kImages[i];
  }
}

TEST(PreprocessTest, MixedShapesArePaddedWithWhiteInCropMode) {
  const ImageBatch batch =
      PreprocessImages({FixtureImage(0), FixtureImage(1), FixtureImage(2)});
  EXPECT_EQ(CountMismatches(batch, "crop.batch_abc.u8"), 0);
}

TEST(PreprocessTest, PadModeIsBitExact) {
  PreprocessOptions options;
  options.mode = PreprocessMode::kPad;
  const ImageBatch batch = PreprocessImages(
      {FixtureImage(0), FixtureImage(1), FixtureImage(2)}, options);
  EXPECT_EQ(CountMismatches(batch, "pad.batch_abc.u8"), 0);
}

TEST(PreprocessTest, HeightUsesPythonHalfToEvenRounding) {
  // 106 * (518 / 148) / 14 is exactly 26.5: Python rounds to 26.
  const ResizedSize e = PreprocessResizedSize(148, 106);
  EXPECT_EQ(e.width, 518);
  EXPECT_EQ(e.height, 364);
  // 27.5 rounds up to 28 (the even neighbour).
  EXPECT_EQ(PreprocessResizedSize(518, 385).height, 392);
  EXPECT_EQ(PreprocessResizedSize(400, 600).height, 784);
  PreprocessOptions pad;
  pad.mode = PreprocessMode::kPad;
  EXPECT_EQ(PreprocessResizedSize(400, 600, pad).height, 518);
  EXPECT_EQ(PreprocessResizedSize(400, 600, pad).width, 350);
}

TEST(PreprocessTest, NetworkSizedImagesPassThroughUnchanged) {
  ImageU8 image(518, 294, 3);
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    image.pixels[i] = static_cast<uint8_t>(i * 7919 % 251);
  }
  const ImageBatch batch = PreprocessImages({image});
  ASSERT_EQ(batch.height, 294);
  ASSERT_EQ(batch.width, 518);
  EXPECT_EQ(batch.pixels[2 * 294 * 518 + 5 * 518 + 7],
            static_cast<float>(image.at(7, 5, 2)) / 255.0f);
}

TEST(PreprocessTest, RejectsEmptyInput) {
  EXPECT_THROW(PreprocessImages({}), InputError);
  EXPECT_THROW(PreprocessImages({ImageU8()}), InputError);
  EXPECT_THROW(ParsePreprocessMode("stretch"), InputError);
}

}  // namespace
}  // namespace vggt_slam
