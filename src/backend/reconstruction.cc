#include "vggt_slam/backend/reconstruction.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "vggt_slam/util/error.h"

namespace vggt_slam {

Matrix34d NodeProjection(const Eigen::Matrix3d& intrinsics,
                         const Eigen::Matrix4d& world_from_node) {
  return intrinsics * world_from_node.inverse().topRows<3>();
}

std::vector<KeyframeCamera> KeyframeTrajectory(const SubmapGraph& graph) {
  std::vector<KeyframeCamera> cameras;
  for (int id = 0; id < graph.num_nodes(); ++id) {
    const GraphNode& node = graph.node(id);
    if (node.in_loop_closure_submap || node.is_overlap_copy) continue;
    const std::string context = "node " + std::to_string(id) + " (submap " +
                                std::to_string(node.submap_index) + ", frame " +
                                std::to_string(node.frame_index) + ")";
    const ProjectiveCamera camera = DecomposeProjection(
        NodeProjection(node.intrinsics, graph.WorldFromNode(id)), context);
    KeyframeCamera keyframe;
    keyframe.keyframe_index = node.keyframe_index;
    keyframe.node_id = id;
    keyframe.submap_index = node.submap_index;
    keyframe.timestamp_s = node.timestamp_s;
    keyframe.image_name = node.image_name;
    keyframe.intrinsics = camera.intrinsics;
    keyframe.world_from_cam = camera.cam_from_world.inverse();
    cameras.push_back(std::move(keyframe));
  }
  // Nodes come in submap order already; keyframe order only differs when a
  // caller numbers keyframes out of order. Unset (-1) indices keep node order.
  const bool all_indexed = std::all_of(
      cameras.begin(), cameras.end(), [](const KeyframeCamera& camera) {
        return camera.keyframe_index >= 0;
      });
  if (all_indexed) {
    std::stable_sort(cameras.begin(),
                     cameras.end(),
                     [](const KeyframeCamera& a, const KeyframeCamera& b) {
                       return a.keyframe_index < b.keyframe_index;
                     });
  }
  return cameras;
}

std::vector<Eigen::Vector3d> WorldPoints(
    const Eigen::Matrix4d& world_from_node,
    const FramePrediction& frame,
    float confidence_threshold,
    int stride,
    std::vector<std::array<uint8_t, 3>>* colors) {
  VGGT_SLAM_CHECK(stride >= 1, "stride must be >= 1, got " << stride);
  const int width = frame.width();
  const int height = frame.height();
  if (frame.confidence.rows() != height || frame.confidence.cols() != width) {
    VGGT_SLAM_THROW_INPUT("frame " << frame.image_name
                                   << ": depth and confidence sizes differ");
  }
  if (colors != nullptr) {
    colors->clear();
    if (frame.rgb.size() != static_cast<size_t>(width) * height * 3) {
      VGGT_SLAM_THROW_INPUT("frame "
                            << frame.image_name << ": " << frame.rgb.size()
                            << " RGB values for a " << width << "x" << height
                            << " frame; expected " << width * height * 3);
    }
  }
  const Eigen::Matrix3d k_inverse = frame.intrinsics.inverse();
  std::vector<Eigen::Vector3d> points;
  for (int v = 0; v < height; v += stride) {
    for (int u = 0; u < width; u += stride) {
      const float depth = frame.depth(v, u);
      if (!(frame.confidence(v, u) > confidence_threshold) ||
          !std::isfinite(depth) || !(depth > 0.0f)) {
        continue;
      }
      const Eigen::Vector3d point_in_cam =
          depth * (k_inverse * Eigen::Vector3d(u, v, 1.0));
      const Eigen::Vector4d point_in_world =
          world_from_node * point_in_cam.homogeneous();
      const double w = point_in_world[3];
      if (!point_in_world.allFinite() ||
          std::abs(w) <= 1e-12 * point_in_world.head<3>().norm()) {
        continue;  // at (or numerically at) infinity
      }
      points.push_back(point_in_world.head<3>() / w);
      if (colors != nullptr) {
        const size_t offset = (static_cast<size_t>(v) * width + u) * 3;
        colors->push_back(
            {frame.rgb[offset], frame.rgb[offset + 1], frame.rgb[offset + 2]});
      }
    }
  }
  return points;
}

ImageF DepthInRecoveredCamera(const Eigen::Matrix4d& world_from_node,
                              const FramePrediction& frame,
                              const Rigid3d& world_from_cam) {
  const Rigid3d cam_from_world = world_from_cam.inverse();
  const Eigen::Matrix3d k_inverse = frame.intrinsics.inverse();
  ImageF depth = ImageF::Zero(frame.height(), frame.width());
  for (int v = 0; v < frame.height(); ++v) {
    for (int u = 0; u < frame.width(); ++u) {
      const double d = frame.depth(v, u);
      if (!(d > 0.0)) continue;
      const Eigen::Vector4d point =
          world_from_node *
          (d * (k_inverse * Eigen::Vector3d(u, v, 1.0))).homogeneous();
      if (!(std::abs(point.w()) > 1e-12)) continue;
      const double z = (cam_from_world * point.hnormalized()).z();
      if (std::isfinite(z) && z > 0.0) depth(v, u) = static_cast<float>(z);
    }
  }
  return depth;
}

}  // namespace vggt_slam
