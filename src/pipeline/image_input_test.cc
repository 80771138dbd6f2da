#include "vggt_slam/pipeline/image_input.h"

#include <gtest/gtest.h>

#include <fstream>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

void Touch(const fs::path& path) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << "x";
}

std::vector<std::string> Names(const ImageInputList& list) {
  std::vector<std::string> names;
  for (const InputImage& image : list.images) names.push_back(image.name);
  return names;
}

TEST(ImageInput, SortsByTheLastNumberInTheName) {
  const fs::path folder = testing::MakeTempDir("image_input_sort");
  // Name order would put frame_10 before frame_2.
  for (const char* name : {"frame_10.png",
                           "frame_2.jpg",
                           "frame_1.PNG",
                           "b.jpg",
                           "a.tiff",
                           "notes.txt",
                           "README"}) {
    Touch(folder / name);
  }
  const ImageInputList list = ListInputImages(folder);
  EXPECT_FALSE(list.from_rgb_txt);
  EXPECT_EQ(
      Names(list),
      (std::vector<std::string>{
          "frame_1.PNG", "frame_2.jpg", "frame_10.png", "a.tiff", "b.jpg"}));
  EXPECT_EQ(list.num_non_images, 2);
  EXPECT_EQ(list.num_listed, 5);
  // Numbered names give their number; the others their position.
  EXPECT_DOUBLE_EQ(list.images[0].timestamp_s, 1.0);
  EXPECT_DOUBLE_EQ(list.images[2].timestamp_s, 10.0);
  EXPECT_DOUBLE_EQ(list.images[3].timestamp_s, 3.0);
  EXPECT_DOUBLE_EQ(list.images[4].timestamp_s, 4.0);
  EXPECT_EQ(list.images[1].path, folder / "frame_2.jpg");
}

TEST(ImageInput, TumAndSevenScenesNamesGiveTheirStamps) {
  const fs::path folder = testing::MakeTempDir("image_input_stamps");
  Touch(folder / "1305031102.211214.png");
  Touch(folder / "1305031102.175304.png");
  const ImageInputList tum = ListInputImages(folder);
  ASSERT_EQ(tum.images.size(), 2u);
  EXPECT_EQ(tum.images[0].name, "1305031102.175304.png");
  EXPECT_DOUBLE_EQ(tum.images[0].timestamp_s, 1305031102.175304);

  const fs::path seven = testing::MakeTempDir("image_input_7scenes");
  Touch(seven / "frame-000012.color.jpg");
  Touch(seven / "frame-000003.color.jpg");
  Touch(seven / "frame-000003.depth.png");  // an image too: it is listed
  const ImageInputList frames = ListInputImages(seven);
  ASSERT_EQ(frames.images.size(), 3u);
  EXPECT_DOUBLE_EQ(frames.images[0].timestamp_s, 3.0);
  EXPECT_DOUBLE_EQ(frames.images[2].timestamp_s, 12.0);
  EXPECT_EQ(frames.images[2].name, "frame-000012.color.jpg");
}

TEST(ImageInput, StrideThenCountLimit) {
  const fs::path folder = testing::MakeTempDir("image_input_stride");
  for (int i = 0; i < 10; ++i)
    Touch(folder / ("f" + std::to_string(i) + ".png"));
  ImageInputOptions options;
  options.image_stride = 3;
  EXPECT_EQ(Names(ListInputImages(folder, options)),
            (std::vector<std::string>{"f0.png", "f3.png", "f6.png", "f9.png"}));
  options.max_image_count = 2;
  const ImageInputList limited = ListInputImages(folder, options);
  EXPECT_EQ(Names(limited), (std::vector<std::string>{"f0.png", "f3.png"}));
  EXPECT_EQ(limited.num_listed, 10);
  options.image_stride = 0;
  EXPECT_THROW(ListInputImages(folder, options), InputError);
}

TEST(ImageInput, RgbTxtGivesOrderAndStamps) {
  const fs::path folder = testing::MakeTempDir("image_input_rgbtxt");
  Touch(folder / "rgb" / "1.png");
  Touch(folder / "rgb" / "2.png");
  std::ofstream(folder / "rgb.txt")
      << "# color images\n# timestamp filename\n"
      << "1305031452.791720 rgb/2.png\n1305031452.823674 rgb/1.png\n";
  const ImageInputList list = ListInputImages(folder);
  EXPECT_TRUE(list.from_rgb_txt);
  EXPECT_EQ(Names(list), (std::vector<std::string>{"rgb/2.png", "rgb/1.png"}));
  EXPECT_DOUBLE_EQ(list.images[0].timestamp_s, 1305031452.791720);
  EXPECT_DOUBLE_EQ(list.images[1].timestamp_s, 1305031452.823674);
  EXPECT_EQ(list.images[1].path, folder / "rgb" / "1.png");

  std::ofstream(folder / "rgb.txt") << "1.0 rgb/1.png\n2.0 rgb/missing.png\n";
  try {
    ListInputImages(folder);
    FAIL() << "a dangling entry must be an error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("rgb.txt:2"), std::string::npos)
        << error.what();
  }
}

TEST(ImageInput, MissingEmptyAndWhitespaceAreErrors) {
  EXPECT_THROW(ListInputImages("/nonexistent/folder"), InputError);
  const fs::path empty = testing::MakeTempDir("image_input_empty");
  try {
    ListInputImages(empty);
    FAIL() << "an empty folder must be an error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find(empty.string()),
              std::string::npos);
  }
  const fs::path spaced = testing::MakeTempDir("image_input_spaces");
  Touch(spaced / "my photo 1.jpg");
  EXPECT_THROW(ListInputImages(spaced), InputError);
}

}  // namespace
}  // namespace vggt_slam
