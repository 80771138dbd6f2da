#include "vggt_slam/io/image.h"

#include <gtest/gtest.h>

#include <fstream>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

TEST(ImageIoTest, PngRoundTripKeepsUnassociatedAlpha) {
  ImageU8 image(5, 3, 4);
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    image.pixels[i] = static_cast<uint8_t>(i * 17);
  }
  image.at(0, 0, 3) = 0;  // fully transparent, colour must survive
  image.at(0, 0, 0) = 200;
  const auto path = testing::MakeTempDir("image_io") / "x.png";
  WriteImage(path, image);
  const ImageU8 back = ReadImage(path);
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.height, 3);
  EXPECT_EQ(back.channels, 4);
  EXPECT_EQ(back.pixels, image.pixels);
}

TEST(ImageIoTest, ReadsTheFixturePngsWithTheirChannels) {
  const auto dir = testing::SharedPath("fixtures/vggt/preprocess_images");
  const ImageU8 rgb = ReadImage(dir / "img_a_640x480.png");
  EXPECT_EQ(rgb.width, 640);
  EXPECT_EQ(rgb.height, 480);
  EXPECT_EQ(rgb.channels, 3);
  const ImageU8 rgba = ReadImage(dir / "img_d_rgba_320x240.png");
  EXPECT_EQ(rgba.channels, 4);
  // The README: a fully transparent corner.
  EXPECT_EQ(rgba.at(0, 0, 3), 0);
}

TEST(ImageIoTest, MissingAndCorruptFilesAreInputErrors) {
  const auto dir = testing::MakeTempDir("image_io_bad");
  EXPECT_THROW(ReadImage(dir / "none.png"), InputError);
  std::ofstream(dir / "bad.png") << "not a png";
  EXPECT_THROW(ReadImage(dir / "bad.png"), InputError);
  EXPECT_THROW(WriteImage(dir / "x.png", ImageU8()), InputError);
}

}  // namespace
}  // namespace vggt_slam
