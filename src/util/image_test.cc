#include "vggt_slam/util/image.h"

#include <gtest/gtest.h>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

ImageU8 Pattern(int width, int height, int channels) {
  ImageU8 image(width, height, channels);
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    image.pixels[i] = static_cast<uint8_t>((i * 37 + i / 7) % 256);
  }
  return image;
}

TEST(ImageTest, SameSizeIsACopy) {
  const ImageU8 image = Pattern(9, 5, 3);
  EXPECT_EQ(ResizeBicubicPillow(image, 9, 5).pixels, image.pixels);
}

TEST(ImageTest, ConstantImagesStayConstant) {
  // The fixed-point taps of every output sum to 1 (up to rounding far below
  // one 8-bit step), so a flat image must stay flat in any direction.
  for (uint8_t value : {0, 1, 128, 254, 255}) {
    const ImageU8 flat(31, 17, 3, value);
    for (auto [w, h] : {std::pair{518, 294},
                        std::pair{7, 3},
                        std::pair{31, 60},
                        std::pair{100, 17}}) {
      const ImageU8 out = ResizeBicubicPillow(flat, w, h);
      ASSERT_EQ(out.width, w);
      ASSERT_EQ(out.height, h);
      for (uint8_t v : out.pixels) ASSERT_EQ(v, value);
    }
  }
}

TEST(ImageTest, HorizontalRampStaysMonotoneAndInRange) {
  ImageU8 ramp(64, 4, 1);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 64; ++x) ramp.at(x, y, 0) = static_cast<uint8_t>(4 * x);
  }
  const ImageU8 down = ResizeBicubicPillow(ramp, 16, 4);
  for (int x = 1; x < 16; ++x)
    EXPECT_GE(down.at(x, 0, 0), down.at(x - 1, 0, 0));
  // The centre of output pixel 8 is input coordinate 34: value about 4*33.5.
  EXPECT_NEAR(down.at(8, 0, 0), 134, 1);
}

TEST(ImageTest, UpscalingOvershootIsClamped) {
  // A hard edge overshoots with the negative cubic lobes; the result must be
  // clamped to [0, 255], not wrap around.
  ImageU8 edge(4, 1, 1);
  edge.pixels = {0, 0, 255, 255};
  const ImageU8 up = ResizeBicubicPillow(edge, 16, 1);
  EXPECT_EQ(up.pixels.front(), 0);
  EXPECT_EQ(up.pixels.back(), 255);
}

TEST(ImageTest, BilinearMatchesTheTriangleFilterByHand) {
  // Downscale 4 -> 2: support 2, output 0 centred at 1.0 weighs inputs
  // 0, 1, 2 by tri(0.25), tri(0.25), tri(0.75) = 3/7, 3/7, 1/7: 200/7 = 28.6;
  // output 1 weighs 1, 2, 3 by 1/7, 3/7, 3/7: 640/7 = 91.4.
  ImageU8 ramp(4, 1, 1);
  ramp.pixels = {0, 40, 80, 120};
  EXPECT_EQ(ResizePillow(ramp, 2, 1, PillowFilter::kBilinear).pixels,
            (std::vector<uint8_t>{29, 91}));
  // Upscale 2 -> 4: centres 0.25, 0.75, 1.25, 1.75 in input pixels. The
  // first and last see one tap; the middle two are exact 1/4 and 3/4
  // blends (25 and 75, no rounding involved).
  ImageU8 step(2, 1, 1);
  step.pixels = {0, 100};
  EXPECT_EQ(ResizePillow(step, 4, 1, PillowFilter::kBilinear).pixels,
            (std::vector<uint8_t>{0, 25, 75, 100}));
  // The same along y (the vertical pass alone).
  ImageU8 column(1, 2, 1);
  column.pixels = {0, 100};
  EXPECT_EQ(ResizePillow(column, 1, 4, PillowFilter::kBilinear).pixels,
            (std::vector<uint8_t>{0, 25, 75, 100}));
  // Bicubic differs on the same input (negative lobes, support 2).
  EXPECT_NE(ResizePillow(step, 4, 1, PillowFilter::kBicubic).pixels,
            (std::vector<uint8_t>{0, 25, 75, 100}));
}

TEST(ImageTest, AlphaCompositesOntoWhiteLikePillow) {
  ImageU8 rgba(4, 1, 4);
  rgba.pixels = {10,
                 20,
                 30,
                 0,  // transparent: white
                 10,
                 20,
                 30,
                 255,  // opaque: unchanged
                 0,
                 0,
                 0,
                 128,  // Pillow's integer blend gives 127
                 200,
                 100,
                 50,
                 64};
  const ImageU8 rgb = ToRgbOnWhite(rgba);
  ASSERT_EQ(rgb.channels, 3);
  EXPECT_EQ(std::vector<uint8_t>(rgb.pixels.begin(), rgb.pixels.begin() + 9),
            (std::vector<uint8_t>{255, 255, 255, 10, 20, 30, 127, 127, 127}));
  // 64/255 of the colour plus 191/255 of white, rounded: about 241, 216, 204.
  EXPECT_NEAR(rgb.pixels[9], 241, 1);
  EXPECT_NEAR(rgb.pixels[10], 216, 1);
  EXPECT_NEAR(rgb.pixels[11], 204, 1);
}

TEST(ImageTest, GrayIsReplicatedAndGrayAlphaDropsAlpha) {
  ImageU8 gray(1, 1, 1);
  gray.pixels = {77};
  EXPECT_EQ(ToRgbOnWhite(gray).pixels, (std::vector<uint8_t>{77, 77, 77}));
  ImageU8 gray_alpha(1, 1, 2);
  gray_alpha.pixels = {77, 0};
  EXPECT_EQ(ToRgbOnWhite(gray_alpha).pixels,
            (std::vector<uint8_t>{77, 77, 77}));
}

TEST(ImageTest, ToRgbDroppingAlphaKeepsTheColourUnderAnyAlpha) {
  ImageU8 rgba(2, 1, 4);
  rgba.pixels = {10, 20, 30, 0, 200, 100, 50, 128};
  EXPECT_EQ(ToRgbDroppingAlpha(rgba).pixels,
            (std::vector<uint8_t>{10, 20, 30, 200, 100, 50}));
  ImageU8 gray(1, 1, 1);
  gray.pixels = {77};
  EXPECT_EQ(ToRgbDroppingAlpha(gray).pixels,
            (std::vector<uint8_t>{77, 77, 77}));
}

TEST(ImageTest, RejectsEmptyImagesAndSizes) {
  EXPECT_THROW(ResizeBicubicPillow(ImageU8(), 4, 4), InputError);
  EXPECT_THROW(ResizeBicubicPillow(Pattern(3, 3, 3), 0, 4), InputError);
}

}  // namespace
}  // namespace vggt_slam
