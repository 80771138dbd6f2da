#include "vggt_slam/pipeline/match_plot.h"

#include <gtest/gtest.h>

#include "vggt_slam/io/image.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// Two uniform grey frames of 3 x 2 tokens of 14 px.
ImageBatch GreyPair() {
  ImageBatch pair;
  pair.num_images = 2;
  pair.height = 28;
  pair.width = 42;
  pair.pixels.assign(2 * pair.FrameSize(), 0.5f);
  return pair;
}

// The canvas layout of match_plot.cc: 16 px margins, a 56 px title band.
constexpr int kLeft = 16, kTop = 56;

TEST(MatchPlot, ReleasedRatiosColourTheRetrievedFrame) {
  MatchScore score;
  score.alpha = 0.9;
  // 5 special tokens (not drawn), then the 6 patches, lowest top-left.
  score.ratio = {9, 9, 9, 9, 9, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
  const std::filesystem::path path =
      testing::MakeTempDir("match_plot") / "pair.png";
  WriteMatchPlot(path, GreyPair(), score, 5);
  const ImageU8 image = ReadImage(path);
  EXPECT_EQ(image.width, 3 * 16 + 2 * 42);
  EXPECT_EQ(image.height, kTop + 28 + 16 + 18 + 30);
  // The query frame is drawn as is: 0.5 -> 128.
  for (int c = 0; c < 3; ++c) EXPECT_EQ(image.at(kLeft + 5, kTop + 5, c), 128);
  // The retrieved frame: turbo from blue (lowest) to red (highest).
  const int right = kLeft + 42 + 16;
  const int low_x = right + 7, low_y = kTop + 7;  // token (0, 0)
  const int high_x = right + 2 * 14 + 7, high_y = kTop + 14 + 7;  // (1, 2)
  EXPECT_GT(image.at(low_x, low_y, 2), image.at(low_x, low_y, 0));
  EXPECT_GT(image.at(high_x, high_y, 0), image.at(high_x, high_y, 2));
  // The title is drawn (alpha 0.9 >= 0.85: accept, in green).
  bool green = false;
  for (int y = 0; y < kTop; ++y) {
    for (int x = 0; x < image.width; ++x) {
      green = green || (image.at(x, y, 1) > 100 && image.at(x, y, 0) < 60 &&
                        image.at(x, y, 2) < 60);
    }
  }
  EXPECT_TRUE(green);
}

TEST(MatchPlot, PaperGammaColourTheQueryFrame) {
  MatchScore score;
  score.alpha = 0.2;
  score.gamma = {0.6, 0.5, 0.4, 0.3, 0.2, 0.1};
  const std::filesystem::path path =
      testing::MakeTempDir("match_plot_paper") / "pair.png";
  WriteMatchPlot(path, GreyPair(), score, 5);
  const ImageU8 image = ReadImage(path);
  const int right = kLeft + 42 + 16;
  for (int c = 0; c < 3; ++c) EXPECT_EQ(image.at(right + 5, kTop + 5, c), 128);
  // Highest gamma at token (0, 0) of the query frame.
  EXPECT_GT(image.at(kLeft + 7, kTop + 7, 0), image.at(kLeft + 7, kTop + 7, 2));
}

TEST(MatchPlot, MapThatDoesNotFitTheGridIsAnInputError) {
  MatchScore score;
  score.ratio = {1, 2, 3};
  const std::filesystem::path path =
      testing::MakeTempDir("match_plot_bad") / "pair.png";
  EXPECT_THROW(WriteMatchPlot(path, GreyPair(), score, 5), InputError);
  EXPECT_FALSE(std::filesystem::exists(path));
}

}  // namespace
}  // namespace vggt_slam
