// keyframes.json: a round trip keeps every number, and a missing or foreign
// file is refused with one line that says what to do.
#include "vggt_slam/pipeline/keyframe_geometry.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

TEST(KeyframeGeometryTest, RoundTripIsExact) {
  KeyframeGeometry k;
  k.keyframe_index = 7;
  k.image_name = "seq/frame-000070.color.jpg";
  k.image_path = "/data/seq/frame-000070.color.jpg";
  k.submap = 2;
  k.frame = 3;
  k.original_width = 640;
  k.original_height = 480;
  k.world_from_node = Eigen::Matrix4d::Random();
  k.world_from_cam =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized());
  k.world_from_cam.translation() = Eigen::Vector3d(M_PI, -1.0 / 3.0, 1e-9);
  k.intrinsics << 421.123456789, 0, 259, 0, 420.987654321, 196, 0, 0, 1;
  k.confidence_threshold = 1.2345678f;
  const fs::path out = testing::MakeTempDir("keyframe_geometry");
  WriteKeyframeGeometry(KeyframeGeometryPath(out), {k, k});
  const std::vector<KeyframeGeometry> read =
      ReadKeyframeGeometry(KeyframeGeometryPath(out));
  ASSERT_EQ(read.size(), 2u);
  const KeyframeGeometry& r = read[1];
  EXPECT_EQ(r.keyframe_index, 7);
  EXPECT_EQ(r.image_name, k.image_name);
  EXPECT_EQ(r.image_path, k.image_path);
  EXPECT_EQ(r.submap, 2);
  EXPECT_EQ(r.frame, 3);
  EXPECT_EQ(r.original_width, 640);
  EXPECT_EQ(r.original_height, 480);
  EXPECT_EQ(r.world_from_node, k.world_from_node);
  EXPECT_EQ(r.world_from_cam.matrix(), k.world_from_cam.matrix());
  EXPECT_EQ(r.intrinsics, k.intrinsics);
  EXPECT_EQ(r.confidence_threshold, k.confidence_threshold);
}

TEST(KeyframeGeometryTest, MissingAndForeignFilesAreRefused) {
  const fs::path out = testing::MakeTempDir("keyframe_geometry_bad");
  EXPECT_TRUE(
      testing::Contains(testing::InputErrorOf([&] {
                          ReadKeyframeGeometry(KeyframeGeometryPath(out));
                        }),
                        "the reconstruction has no keyframe depth to lift"));
  fs::create_directories(out / "cache");
  WriteFileAtomically(KeyframeGeometryPath(out),
                      [](std::ostream& o) { o << R"({"format": "other"})"; });
  EXPECT_TRUE(testing::Contains(testing::InputErrorOf([&] {
                                  ReadKeyframeGeometry(
                                      KeyframeGeometryPath(out));
                                }),
                                "is not a vggt-slam-keyframes/1 file"));
  WriteFileAtomically(KeyframeGeometryPath(out), [](std::ostream& o) {
    o << R"({"format": "vggt-slam-keyframes/1", "keyframes": [{"submap": 1}]})";
  });
  EXPECT_TRUE(testing::Contains(testing::InputErrorOf([&] {
                                  ReadKeyframeGeometry(
                                      KeyframeGeometryPath(out));
                                }),
                                "is malformed"));
}

}  // namespace
}  // namespace vggt_slam
