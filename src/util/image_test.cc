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

TEST(ImageTest, RejectsEmptyImagesAndSizes) {
  EXPECT_THROW(ResizeBicubicPillow(ImageU8(), 4, 4), InputError);
  EXPECT_THROW(ResizeBicubicPillow(Pattern(3, 3, 3), 0, 4), InputError);
}

}  // namespace
}  // namespace vggt_slam
