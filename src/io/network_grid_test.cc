#include "vggt_slam/io/network_grid.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
using testing::Contains;
using testing::InputErrorOf;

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

TEST(KnownIntrinsicsOnGrid, LandscapeResizeByHand) {
  // 640x480 -> width 518: scale 518 / 640 = 0.809375 both ways before
  // rounding, height 388.5 -> 392 (28 x 14), no crop. VGGT's pixel centres
  // are at integers, COLMAP's at +0.5: c_grid = c * s - 0.5.
  const Eigen::Matrix3d k =
      KnownIntrinsicsOnGrid({585.0, 590.0, 320.5, 240.5}, 640, 480, 518, 392);
  EXPECT_NEAR(k(0, 0), 585.0 * 518 / 640, 1e-12);
  EXPECT_NEAR(k(1, 1), 590.0 * 392 / 480, 1e-12);
  EXPECT_NEAR(k(0, 2), 320.5 * 518 / 640 - 0.5, 1e-12);
  EXPECT_NEAR(k(1, 2), 240.5 * 392 / 480 - 0.5, 1e-12);
  EXPECT_EQ(k(0, 1), 0.0);
  EXPECT_EQ(k(2, 0), 0.0);
  EXPECT_EQ(k(2, 1), 0.0);
  EXPECT_EQ(k(2, 2), 1.0);
}

TEST(KnownIntrinsicsOnGrid, PortraitCropByHand) {
  // 480x640 -> width 518, height 640 * 518 / 480 = 690.67 -> 686 (49 x 14),
  // then (686 - 518) / 2 = 84 rows cropped above.
  const Eigen::Matrix3d k =
      KnownIntrinsicsOnGrid({500.0, 500.0, 240.0, 320.0}, 480, 640, 518, 518);
  EXPECT_NEAR(k(0, 0), 500.0 * 518 / 480, 1e-12);
  EXPECT_NEAR(k(1, 1), 500.0 * 686 / 640, 1e-12);
  EXPECT_NEAR(k(0, 2), 240.0 * 518 / 480 - 0.5, 1e-12);
  EXPECT_NEAR(k(1, 2), 320.0 * 686 / 640 - 0.5 - 84, 1e-12);
}

TEST(KnownIntrinsicsOnGrid, ProjectsWhereTheOriginalCameraDoes) {
  // A point seen by the original camera (COLMAP convention) and by the grid
  // camera lands on the same image point through the grid mapping.
  const std::array<double, 4> original = {585.0, 585.0, 318.0, 243.0};
  for (const auto& [w, h, gw, gh] : {std::array{640, 480, 518, 392},
                                     std::array{480, 640, 518, 518},
                                     std::array{640, 480, 640, 480}}) {
    const Eigen::Matrix3d k = KnownIntrinsicsOnGrid(original, w, h, gw, gh);
    const NetworkGridMapping mapping =
        ComputeNetworkGridMapping(w, h, gw, gh, "test");
    for (const Eigen::Vector3d& point :
         {Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(-1.0, 0.7, 3.5)}) {
      const Eigen::Vector2d in_original(
          original[0] * point.x() / point.z() + original[2],
          original[1] * point.y() / point.z() + original[3]);
      const Eigen::Vector2d on_grid = (k * point).hnormalized();
      EXPECT_LT((mapping.GridToOriginal(on_grid) - in_original).norm(), 1e-9)
          << w << "x" << h << " -> " << gw << "x" << gh;
    }
  }
}

TEST(KnownIntrinsicsOnGrid, GridThatIsNotTheNetworksIsAnInputError) {
  const std::string error = InputErrorOf([] {
    KnownIntrinsicsOnGrid({585, 585, 320, 240}, 640, 480, 518, 400);
  });
  EXPECT_TRUE(Contains(error, "--intrinsics")) << error;
}

}  // namespace
}  // namespace vggt_slam
