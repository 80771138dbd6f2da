#include "vggt_slam/pipeline/image_retrieval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// Points on a line in 2-D: distances are |x_i - x_j|.
DescriptorMatrix OnALine(const std::vector<float>& xs) {
  DescriptorMatrix m(xs.size(), 2);
  for (size_t i = 0; i < xs.size(); ++i) m.row(i) << xs[i], 0.0f;
  return m;
}

TEST(ImageRetrievalTest, NeighboursAreTheOtherImagesNearestFirst) {
  const auto matches = FindImageNeighbors(OnALine({0.0f, 1.0f, 3.0f, 7.0f}), 2);
  ASSERT_EQ(matches.size(), 4u);
  // Image 0: 1 (d 1), 2 (d 3). Never itself.
  ASSERT_EQ(matches[0].size(), 2u);
  EXPECT_EQ(matches[0][0].image, 1);
  EXPECT_DOUBLE_EQ(matches[0][0].distance, 1.0);
  EXPECT_EQ(matches[0][1].image, 2);
  EXPECT_DOUBLE_EQ(matches[0][1].distance, 3.0);
  // Image 2: 1 (d 2), 0 (d 3).
  EXPECT_EQ(matches[2][0].image, 1);
  EXPECT_EQ(matches[2][1].image, 0);
  // Image 3: 2 (d 4), 1 (d 6).
  EXPECT_EQ(matches[3][0].image, 2);
  EXPECT_DOUBLE_EQ(matches[3][1].distance, 6.0);
}

TEST(ImageRetrievalTest, TiesGoToTheLowerIndexAndTopKIsCapped) {
  // Image 1 is at distance 1 from both 0 and 2.
  const auto matches = FindImageNeighbors(OnALine({0.0f, 1.0f, 2.0f}), 5);
  ASSERT_EQ(matches[1].size(), 2u);
  EXPECT_EQ(matches[1][0].image, 0);
  EXPECT_EQ(matches[1][1].image, 2);
  EXPECT_EQ(matches[0].size(), 2u);  // only two other images exist
  EXPECT_TRUE(FindImageNeighbors(OnALine({4.0f}), 3)[0].empty());
  EXPECT_THROW(FindImageNeighbors(OnALine({0.0f, 1.0f}), 0), InputError);
}

TEST(ImageRetrievalTest, JsonLayout) {
  ImageNeighbors neighbors;
  neighbors.images = {"a.png", "b.png", "c.png"};
  neighbors.matches = {{{2, 0.25}, {1, 0.5}}, {{0, 0.5}}, {}};
  const nlohmann::json json =
      nlohmann::json::parse(ImageNeighborsToJson(neighbors));
  EXPECT_EQ(json["images"], (nlohmann::json{"a.png", "b.png", "c.png"}));
  ASSERT_EQ(json["neighbors"].size(), 3u);
  const nlohmann::json& first = json["neighbors"][0];
  EXPECT_EQ(first["query"], "a.png");
  ASSERT_EQ(first["matches"].size(), 2u);
  EXPECT_EQ(first["matches"][0]["image"], "c.png");
  EXPECT_DOUBLE_EQ(first["matches"][0]["distance"].get<double>(), 0.25);
  EXPECT_EQ(first["matches"][1]["image"], "b.png");
  EXPECT_TRUE(json["neighbors"][2]["matches"].empty());
}

TEST(ImageRetrievalTest, OptionsAreChecked) {
  ImageRetrievalOptions options;
  std::string why;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("image_path"), std::string::npos);
  options.image_path = "images";
  options.top_k = 0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("top_k"), std::string::npos);
  options.top_k = 5;
  EXPECT_TRUE(options.Check(&why)) << why;
  EXPECT_THROW(RetrieveImages(ImageRetrievalOptions{}), InputError);
}

}  // namespace
}  // namespace vggt_slam
