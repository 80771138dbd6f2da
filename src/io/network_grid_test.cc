#include "vggt_slam/io/network_grid.h"

#include <gtest/gtest.h>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// The sizes of ../shared/fixtures/vggt/README.md, table of section 2e.
TEST(NetworkGrid, PreprocessedHeightsMatchTheFixtures) {
  EXPECT_EQ(PreprocessedHeight(640, 480, 518), 392);
  EXPECT_EQ(PreprocessedHeight(400, 600, 518), 784);
  EXPECT_EQ(PreprocessedHeight(500, 281, 518), 294);
  EXPECT_EQ(PreprocessedHeight(320, 240, 518), 392);
  // 106 * (518 / 148) / 14 is exactly 26.5: half to even gives 26.
  EXPECT_EQ(PreprocessedHeight(148, 106, 518), 364);
}

TEST(NetworkGrid, PortraitImagesAreCentreCropped) {
  // README: "518x784, then crop to 518x518; rows 133..650 are kept".
  const NetworkGridMapping mapping =
      ComputeNetworkGridMapping(400, 600, 518, 518, "test");
  EXPECT_EQ(mapping.resized_height, 784);
  EXPECT_EQ(mapping.crop_top_px, 133);
  // The top edge of grid row 0 is the top edge of resized row 133.
  EXPECT_NEAR(
      mapping.GridToOriginal({-0.5, -0.5}).y(), 133.0 * 600 / 784, 1e-12);
}

TEST(NetworkGrid, EdgesMapToEdges) {
  const NetworkGridMapping mapping =
      ComputeNetworkGridMapping(640, 480, 518, 392, "test");
  EXPECT_EQ(mapping.crop_top_px, 0);
  // Grid pixel edges (VGGT centres at integers) land on the image edges.
  EXPECT_NEAR(mapping.GridToOriginal({-0.5, -0.5}).x(), 0.0, 1e-12);
  EXPECT_NEAR(mapping.GridToOriginal({-0.5, -0.5}).y(), 0.0, 1e-12);
  EXPECT_NEAR(mapping.GridToOriginal({517.5, 391.5}).x(), 640.0, 1e-12);
  EXPECT_NEAR(mapping.GridToOriginal({517.5, 391.5}).y(), 480.0, 1e-12);
  // The centre of grid pixel 0 is half a grid pixel inside.
  EXPECT_NEAR(mapping.GridToOriginal({0, 0}).x(), 0.5 * 640 / 518, 1e-12);
}

TEST(NetworkGrid, PinholeProjectsLikeTheGridCameraMappedBack) {
  const NetworkGridMapping mapping =
      ComputeNetworkGridMapping(400, 600, 518, 518, "test");
  Eigen::Matrix3d k_grid;
  k_grid << 420.0, 0.0, 259.0, 0.0, 410.0, 259.0, 0.0, 0.0, 1.0;
  const std::array<double, 4> pinhole =
      PinholeAtOriginalResolution(mapping, k_grid);
  for (const Eigen::Vector3d& point :
       {Eigen::Vector3d(0.1, -0.2, 2.0), Eigen::Vector3d(-1.0, 0.7, 3.5)}) {
    const Eigen::Vector3d grid = k_grid * point;
    const Eigen::Vector2d expected =
        mapping.GridToOriginal(grid.head<2>() / grid.z());
    const Eigen::Vector2d colmap(
        pinhole[0] * point.x() / point.z() + pinhole[2],
        pinhole[1] * point.y() / point.z() + pinhole[3]);
    EXPECT_LT((colmap - expected).norm(), 1e-9);
  }
}

TEST(NetworkGrid, IntrinsicsOnGridInvertsPinholeAtOriginalResolution) {
  // A portrait image, so that the crop enters too.
  const NetworkGridMapping mapping =
      ComputeNetworkGridMapping(480, 640, 518, 518, "test");
  ASSERT_GT(mapping.crop_top_px, 0);
  const std::array<double, 4> pinhole = {525.0, 520.0, 239.5, 319.5};
  const Eigen::Matrix3d k_grid = IntrinsicsOnGrid(mapping, pinhole);
  EXPECT_EQ(k_grid(0, 1), 0.0);
  EXPECT_EQ(k_grid(2, 2), 1.0);
  const std::array<double, 4> back =
      PinholeAtOriginalResolution(mapping, k_grid);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(back[i], pinhole[i], 1e-9) << i;
}

TEST(NetworkGrid, IdentityWhenTheGridIsTheImage) {
  const NetworkGridMapping mapping =
      ComputeNetworkGridMapping(640, 480, 640, 480, "test");
  EXPECT_EQ(mapping.GridToOriginal({10, 20}), Eigen::Vector2d(10.5, 20.5));
}

TEST(NetworkGrid, MismatchedGridNamesTheContext) {
  try {
    ComputeNetworkGridMapping(640, 480, 518, 378, "frame 3 (a.png)");
    FAIL() << "a grid the preprocessing cannot produce must be refused";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("frame 3 (a.png)"),
              std::string::npos);
    EXPECT_NE(std::string(error.what()).find("518x392"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace vggt_slam
