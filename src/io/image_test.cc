#include "vggt_slam/io/image.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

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

// BT.601 luma of the RGB that ReadImage decodes, rounded (OpenCV's RGB2GRAY).
uint8_t WeightedGray(const ImageU8& rgb, int x, int y) {
  return static_cast<uint8_t>(0.299 * rgb.at(x, y, 0) +
                              0.587 * rgb.at(x, y, 1) +
                              0.114 * rgb.at(x, y, 2) + 0.5);
}

TEST(ImageIoTest, GrayOfAJpegIsItsLumaWithinARoundingStep) {
  const auto path =
      testing::SharedPath("data/sevenscenes_redkitchen/frame-000000.color.jpg");
  const ImageU8 rgb = ReadImage(path);
  const ImageU8 gray = ReadGrayImage(path);
  ASSERT_EQ(gray.channels, 1);
  ASSERT_EQ(gray.width, rgb.width);
  ASSERT_EQ(gray.height, rgb.height);
  int num_different = 0;
  for (int y = 0; y < gray.height; ++y) {
    for (int x = 0; x < gray.width; ++x) {
      const int step = std::abs(gray.at(x, y, 0) - WeightedGray(rgb, x, y));
      // Saturated colours clip in the decoded RGB, so luma may differ more.
      EXPECT_LE(step, 8) << x << "," << y;
      num_different += step != 0 ? 1 : 0;
    }
  }
  EXPECT_LT(num_different, gray.width * gray.height / 20);
}

TEST(ImageIoTest, GrayOfAPngIsToGrayTheWeightedSumOfItsRgbOnWhite) {
  const auto dir = testing::SharedPath("fixtures/vggt/preprocess_images");
  for (const char* name : {"img_a_640x480.png", "img_d_rgba_320x240.png"}) {
    const ImageU8 rgb = ToRgbOnWhite(ReadImage(dir / name));
    const ImageU8 gray = ReadGrayImage(dir / name);
    EXPECT_EQ(gray.pixels, ToGray(ReadImage(dir / name)).pixels);
    ASSERT_EQ(gray.channels, 1);
    ASSERT_EQ(gray.width, rgb.width);
    for (int y = 0; y < gray.height; ++y) {
      for (int x = 0; x < gray.width; ++x) {
        // OpenCV's fixed-point weights round like the float ones but for
        // ties; one step at most.
        EXPECT_LE(std::abs(gray.at(x, y, 0) - WeightedGray(rgb, x, y)), 1)
            << name << " " << x << "," << y;
      }
    }
  }
}

TEST(ImageIoTest, GrayRefusesWhatReadImageRefuses) {
  const auto dir = testing::MakeTempDir("image_io_gray_bad");
  EXPECT_THROW(ReadGrayImage(dir / "none.jpg"), InputError);
  std::ofstream(dir / "bad.jpg") << "\xFF\xD8 not a jpeg";
  EXPECT_THROW(ReadGrayImage(dir / "bad.jpg"), InputError);
  // A JPEG cut in half: libjpeg only warns, ReadImage refuses it.
  std::ifstream full(
      testing::SharedPath("data/sevenscenes_redkitchen/frame-000000.color.jpg"),
      std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(full)),
                                std::istreambuf_iterator<char>());
  std::ofstream(dir / "cut.jpg", std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  EXPECT_THROW(ReadImage(dir / "cut.jpg"), InputError);
  try {
    ReadGrayImage(dir / "cut.jpg");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("truncated"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace vggt_slam
