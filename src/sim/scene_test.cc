#include "vggt_slam/sim/scene.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

Eigen::Matrix3d TestIntrinsics() {
  Eigen::Matrix3d k;
  k << 100.0, 0.0, 32.0, 0.0, 100.0, 24.0, 0.0, 0.0, 1.0;
  return k;
}

SceneBox Box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  SceneBox box;
  box.min_corner = lo;
  box.max_corner = hi;
  return box;
}

TEST(SyntheticSceneTest, WallOfTheEnclosureHasConstantZDepth) {
  // A fronto-parallel wall at z = 1 has z-depth 1 at every pixel.
  SyntheticScene scene;
  scene.SetEnclosure(
      Box(Eigen::Vector3d(-2, -2, -1), Eigen::Vector3d(2, 2, 1)));
  const ImageF depth =
      scene.RenderDepth(Rigid3d::Identity(), TestIntrinsics(), 64, 48);
  EXPECT_NEAR(depth.minCoeff(), 1.0f, 1e-6);
  EXPECT_NEAR(depth.maxCoeff(), 1.0f, 1e-6);
}

TEST(SyntheticSceneTest, RotatedCameraSeesTheSideWall) {
  SyntheticScene scene;
  scene.SetEnclosure(
      Box(Eigen::Vector3d(-1.5, -2, -2), Eigen::Vector3d(3, 2, 2)));
  // Optical axis along world +x: camera z = world x.
  Rigid3d world_from_cam = Rigid3d::Identity();
  world_from_cam.linear() =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  world_from_cam.translation() = Eigen::Vector3d(0.5, 0, 0);
  const ImageF depth =
      scene.RenderDepth(world_from_cam, TestIntrinsics(), 64, 48);
  EXPECT_NEAR(depth(24, 32), 2.5f, 1e-6);
  EXPECT_NEAR(depth(0, 0), 2.5f, 1e-6);
}

TEST(SyntheticSceneTest, SolidBoxOccludesTheWallBehindIt) {
  SyntheticScene scene;
  scene.SetEnclosure(
      Box(Eigen::Vector3d(-2, -2, -2), Eigen::Vector3d(2, 2, 2)));
  scene.AddSolidBox(
      Box(Eigen::Vector3d(-0.1, -0.1, 0.5), Eigen::Vector3d(0.1, 0.1, 0.7)));
  const ImageF depth =
      scene.RenderDepth(Rigid3d::Identity(), TestIntrinsics(), 64, 48);
  // Principal point (32, 24) looks straight at the box's near face ...
  EXPECT_NEAR(depth(24, 32), 0.5f, 1e-6);
  // ... a corner pixel passes beside it: x/z = -0.32 at z = 0.5 is -0.16.
  EXPECT_NEAR(depth(0, 0), 2.0f, 1e-6);
}

TEST(SyntheticSceneTest, PlanesAndMisses) {
  SyntheticScene scene;
  EXPECT_TRUE(std::isinf(
      scene.CastRay(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ())));
  // 0 x + 0 y + 2 z = 4 is the plane z = 2.
  scene.AddPlane(Eigen::Vector3d(0, 0, 2), 4.0);
  EXPECT_NEAR(scene.CastRay(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()),
              2.0,
              1e-12);
  EXPECT_TRUE(std::isinf(
      scene.CastRay(Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitZ())));
  const Eigen::Vector3d oblique = Eigen::Vector3d(1, 0, 1).normalized();
  EXPECT_NEAR(scene.CastRay(Eigen::Vector3d::Zero(), oblique),
              2.0 * std::sqrt(2.0),
              1e-12);
  const ImageF depth =
      scene.RenderDepth(Rigid3d::Identity(), TestIntrinsics(), 64, 48);
  EXPECT_NEAR(depth.minCoeff(), 2.0f, 1e-6);
  EXPECT_NEAR(depth.maxCoeff(), 2.0f, 1e-6);
  // Looking away from the plane: nothing is hit.
  Rigid3d away = Rigid3d::Identity();
  away.linear() =
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_EQ(scene.RenderDepth(away, TestIntrinsics(), 8, 6).maxCoeff(), 0.0f);
}

std::vector<Rigid3d> LineTrajectory() {
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 50; ++i) {
    Rigid3d pose = Rigid3d::Identity();
    pose.translation() =
        Eigen::Vector3d(0.04 * i, 0.3 * std::sin(0.1 * i), 1.0);
    poses.push_back(pose);
  }
  return poses;
}

TEST(MakeRoomAroundTrajectoryTest, RoomEnclosesTheCamerasWithClearance) {
  const std::vector<Rigid3d> poses = LineTrajectory();
  RoomOptions options;
  const SyntheticScene scene = MakeRoomAroundTrajectory(poses, options);
  ASSERT_TRUE(scene.has_enclosure());
  EXPECT_FALSE(scene.solid_boxes().empty());
  EXPECT_LE(scene.solid_boxes().size(),
            static_cast<size_t>(6 * options.panels_per_wall +
                                options.num_interior_boxes));
  for (const Rigid3d& pose : poses) {
    const Eigen::Vector3d c = pose.translation();
    EXPECT_TRUE(
        ((c - scene.enclosure().min_corner).array() >= options.margin_m - 1e-12)
            .all());
    EXPECT_TRUE(
        ((scene.enclosure().max_corner - c).array() >= options.margin_m - 1e-12)
            .all());
    for (const SceneBox& box : scene.solid_boxes()) {
      const Eigen::Vector3d below = (box.min_corner - c).cwiseMax(0.0);
      const Eigen::Vector3d above = (c - box.max_corner).cwiseMax(0.0);
      EXPECT_GE((below + above).norm(), options.camera_clearance_m);
    }
    // The room is closed: every direction hits something within it.
    for (int axis = 0; axis < 3; ++axis) {
      for (double sign : {-1.0, 1.0}) {
        const double t = scene.CastRay(c, sign * Eigen::Vector3d::Unit(axis));
        EXPECT_TRUE(std::isfinite(t));
        EXPECT_GE(t, options.camera_clearance_m);
      }
    }
  }
}

TEST(MakeRoomAroundTrajectoryTest, LayoutDependsOnlyOnTheSeed) {
  const std::vector<Rigid3d> poses = LineTrajectory();
  RoomOptions options;
  const SyntheticScene a = MakeRoomAroundTrajectory(poses, options);
  const SyntheticScene b = MakeRoomAroundTrajectory(poses, options);
  options.seed = 1;
  const SyntheticScene c = MakeRoomAroundTrajectory(poses, options);
  ASSERT_EQ(a.solid_boxes().size(), b.solid_boxes().size());
  for (size_t i = 0; i < a.solid_boxes().size(); ++i) {
    EXPECT_EQ(a.solid_boxes()[i].min_corner, b.solid_boxes()[i].min_corner);
    EXPECT_EQ(a.solid_boxes()[i].max_corner, b.solid_boxes()[i].max_corner);
  }
  EXPECT_NE(a.solid_boxes()[0].min_corner, c.solid_boxes()[0].min_corner);
}

TEST(MakeRoomAroundTrajectoryTest, RejectsBadInput) {
  EXPECT_THROW(MakeRoomAroundTrajectory({}), InputError);
  RoomOptions options;
  options.margin_m = 0.0;
  EXPECT_THROW(MakeRoomAroundTrajectory(LineTrajectory(), options), InputError);
}

}  // namespace
}  // namespace vggt_slam
