#include "vggt_slam/backend/reconstruction.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "vggt_slam/backend/sl4.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

Eigen::Matrix3d RandomRotation(std::mt19937* rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Quaterniond q(normal(*rng), normal(*rng), normal(*rng), normal(*rng));
  return q.normalized().toRotationMatrix();
}

Eigen::Matrix3d RandomIntrinsics(std::mt19937* rng) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  k(0, 0) = 200.0 + 800.0 * uniform(*rng);
  k(1, 1) = k(0, 0) * (0.8 + 0.4 * uniform(*rng));
  k(0, 1) = 5.0 * (uniform(*rng) - 0.5);  // skew
  k(0, 2) = 100.0 + 300.0 * uniform(*rng);
  k(1, 2) = 100.0 + 200.0 * uniform(*rng);
  return k;
}

TEST(NodeProjection, OfARigidNodeIsTheCameraMatrix) {
  std::mt19937 rng(33);
  const Eigen::Matrix3d k = RandomIntrinsics(&rng);
  Rigid3d world_from_cam = Rigid3d::Identity();
  world_from_cam.linear() = RandomRotation(&rng);
  world_from_cam.translation() = Eigen::Vector3d(1, 2, 3);
  // A similarity node (submap scale 2.5) maps to the same camera.
  Sim3d similarity;
  similarity.scale = 2.5;
  similarity.rotation = world_from_cam.linear();
  similarity.translation = world_from_cam.translation();
  const Eigen::Matrix4d h = Sl4FromSim3(similarity, "node");
  const ProjectiveCamera camera =
      DecomposeProjection(NodeProjection(k, h), "node");
  EXPECT_LT((camera.intrinsics - k).norm(), 1e-9 * k.norm());
  EXPECT_LT((camera.cam_from_world.inverse().matrix() - world_from_cam.matrix())
                .norm(),
            1e-10);
}

FramePrediction Frame(int keyframe, double focal, float depth_scale) {
  FramePrediction frame;
  frame.keyframe_index = keyframe;
  frame.timestamp_s = 100.0 + keyframe;
  frame.image_name = std::to_string(keyframe) + ".png";
  frame.intrinsics << focal, 0, 4, 0, focal, 3, 0, 0, 1;
  frame.depth = ImageF::Constant(6, 8, 2.0f * depth_scale);
  frame.confidence.resize(6, 8);
  for (int v = 0; v < 6; ++v) {
    for (int u = 0; u < 8; ++u) frame.confidence(v, u) = 1.0f + (u + v) % 4;
  }
  return frame;
}

TEST(KeyframeTrajectory, ListsEachKeyframeOnceWithTheEarlierCopy) {
  // Two submaps [0, 1, 2] and [2, 3]; the second predicts keyframe 2 with
  // another focal length and half the scale. Cameras move along their
  // optical axis, which K_p^-1 K_c (a focal change) leaves unchanged.
  SubmapPrediction first;
  first.submap_index = 0;
  for (int k = 0; k < 3; ++k) {
    FramePrediction frame = Frame(k, 10.0, 1.0f);
    frame.cam_from_world.translation() = Eigen::Vector3d(0, 0, -0.5 * k);
    first.frames.push_back(frame);
  }
  SubmapPrediction second;
  second.submap_index = 1;
  for (int k = 2; k < 4; ++k) {
    FramePrediction frame = Frame(k, 12.0, 0.5f);
    frame.cam_from_world.translation() = Eigen::Vector3d(0, 0, -0.25 * (k - 2));
    second.frames.push_back(frame);
  }
  SubmapGraph graph;
  graph.AddSubmap(first);
  graph.AddSubmap(second);
  const std::vector<KeyframeCamera> cameras = KeyframeTrajectory(graph);
  ASSERT_EQ(cameras.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(cameras[static_cast<size_t>(k)].keyframe_index, k);
    EXPECT_DOUBLE_EQ(cameras[static_cast<size_t>(k)].timestamp_s, 100.0 + k);
    // Cameras move 0.5 m along z per keyframe in submap 0's scale.
    EXPECT_LT((cameras[static_cast<size_t>(k)].world_from_cam.translation() -
               Eigen::Vector3d(0, 0, 0.5 * k))
                  .norm(),
              1e-9)
        << k;
  }
  // Keyframe 2 comes from submap 0 (node 2), with submap 0's intrinsics.
  EXPECT_EQ(cameras[2].node_id, 2);
  EXPECT_EQ(cameras[2].submap_index, 0);
  EXPECT_LT((cameras[2].intrinsics - first.frames[2].intrinsics).norm(), 1e-9);
  // Keyframe 3's corrected K' is submap 1's K seen through the inter edge:
  // the calibration is made consistent with the overlap frame's, K_p.
  EXPECT_LT((cameras[3].intrinsics - first.frames[2].intrinsics).norm(), 1e-9);
}

TEST(WorldPoints, MapsConfidentPixelsThroughTheNode) {
  FramePrediction frame = Frame(0, 10.0, 1.0f);
  frame.rgb.assign(6 * 8 * 3, 0);
  for (size_t i = 0; i < frame.rgb.size(); ++i) {
    frame.rgb[i] = static_cast<uint8_t>(i % 251);
  }
  frame.depth(0, 0) = -1.0f;  // never a point
  Sim3d similarity;
  similarity.scale = 3.0;
  similarity.rotation =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  similarity.translation = Eigen::Vector3d(1, -1, 2);
  const Eigen::Matrix4d h = Sl4FromSim3(similarity, "node");
  std::vector<std::array<uint8_t, 3>> colors;
  const float threshold = 2.5f;  // keeps confidences 3 and 4
  const std::vector<Eigen::Vector3d> points =
      WorldPoints(h, frame, threshold, 1, &colors);
  ASSERT_EQ(points.size(), colors.size());
  size_t index = 0;
  for (int v = 0; v < 6; ++v) {
    for (int u = 0; u < 8; ++u) {
      if (!(frame.confidence(v, u) > threshold) || frame.depth(v, u) <= 0) {
        continue;
      }
      ASSERT_LT(index, points.size());
      const Eigen::Vector3d in_cam =
          frame.depth(v, u) *
          (frame.intrinsics.inverse() * Eigen::Vector3d(u, v, 1.0));
      EXPECT_LT((points[index] - similarity * in_cam).norm(), 1e-5);
      const size_t offset = (static_cast<size_t>(v) * 8 + u) * 3;
      EXPECT_EQ(colors[index][0], frame.rgb[offset]);
      EXPECT_EQ(colors[index][2], frame.rgb[offset + 2]);
      ++index;
    }
  }
  EXPECT_EQ(index, points.size());
  EXPECT_GT(points.size(), 10u);
  // Stride 2 keeps every second pixel in both directions.
  EXPECT_LT(WorldPoints(h, frame, threshold, 2).size(), points.size() / 2);
  frame.rgb.clear();
  EXPECT_THROW(WorldPoints(h, frame, threshold, 1, &colors), InputError);
}

// A node that is a similarity and a camera that is its rigid part: each
// depth is the point's z in that camera, i.e. the predicted depth times the
// scale; a camera rotated away sees points behind it as no depth.
TEST(DepthInRecoveredCamera, ReproducesThePointsOfTheNode) {
  FramePrediction frame = Frame(0, 10.0, 1.0f);
  frame.depth(0, 0) = -1.0f;
  frame.depth(1, 1) = 0.0f;
  Sim3d similarity;
  similarity.scale = 2.5;
  similarity.rotation =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  similarity.translation = Eigen::Vector3d(0.5, 1, -2);
  const Eigen::Matrix4d h = Sl4FromSim3(similarity, "node");
  Rigid3d world_from_cam;
  world_from_cam.linear() = similarity.rotation;
  world_from_cam.translation() = similarity.translation;
  const ImageF depth = DepthInRecoveredCamera(h, frame, world_from_cam);
  ASSERT_EQ(depth.rows(), frame.depth.rows());
  ASSERT_EQ(depth.cols(), frame.depth.cols());
  EXPECT_EQ(depth(0, 0), 0.0f);
  EXPECT_EQ(depth(1, 1), 0.0f);
  for (int v = 0; v < frame.height(); ++v) {
    for (int u = 0; u < frame.width(); ++u) {
      if (frame.depth(v, u) > 0.0f) {
        EXPECT_NEAR(depth(v, u), 2.5 * frame.depth(v, u), 1e-5)
            << u << "," << v;
      }
    }
  }
  Rigid3d turned = world_from_cam;
  turned.linear() =
      world_from_cam.linear() *
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_TRUE(DepthInRecoveredCamera(h, frame, turned).isZero(0.0));
}

}  // namespace
}  // namespace vggt_slam
