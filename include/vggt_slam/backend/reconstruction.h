// Global reconstruction from the optimised graph (METHOD.md §6): cameras from
// P_i = [K_i | 0] H_i^-1, world points X_w = H_i [X_i; 1].
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "vggt_slam/backend/submap_graph.h"
#include "vggt_slam/frontend/submap.h"
#include "vggt_slam/geometry/projective.h"
#include "vggt_slam/geometry/rigid.h"

namespace vggt_slam {

// P = [K | 0] H^-1: maps homogeneous world points to the node's image.
Matrix34d NodeProjection(const Eigen::Matrix3d& intrinsics,
                         const Eigen::Matrix4d& world_from_node);

struct KeyframeCamera {
  int keyframe_index = -1;
  int node_id = -1;
  int submap_index = -1;
  double timestamp_s = 0.0;
  std::string image_name;
  Eigen::Matrix3d intrinsics = Eigen::Matrix3d::Identity();  // corrected K'
  Rigid3d world_from_cam = Rigid3d::Identity();
};
// Each keyframe once, in keyframe order (node order when keyframe indices are
// unset): the copy of the earliest regular submap wins, loop-closure nodes are
// skipped.
std::vector<KeyframeCamera> KeyframeTrajectory(const SubmapGraph& graph);

// World points of the pixels of `frame` with confidence > threshold (every
// `stride`-th pixel in both directions), X_w = H [D K^-1 [u v 1]; 1]
// de-homogenised; points with non-finite or non-positive depth or at infinity
// are dropped. `colors`, when given, receives the matching RGB of frame.rgb
// (must then be filled).
std::vector<Eigen::Vector3d> WorldPoints(
    const Eigen::Matrix4d& world_from_node,
    const FramePrediction& frame,
    float confidence_threshold,
    int stride = 1,
    std::vector<std::array<uint8_t, 3>>* colors = nullptr);

// The depth map that reproduces the back end's points with the recovered
// camera: for each pixel, the z in `world_from_cam`'s camera of its world
// point X_w = H [D K^-1 (u, v, 1); 1] (METHOD.md §6), so that an export built
// from (camera, depth) holds exactly the points WorldPoints gives. 0 where
// the prediction has no depth or the point is at infinity or behind the
// camera.
ImageF DepthInRecoveredCamera(const Eigen::Matrix4d& world_from_node,
                              const FramePrediction& frame,
                              const Rigid3d& world_from_cam);

}  // namespace vggt_slam
