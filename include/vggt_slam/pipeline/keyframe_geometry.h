// OUT/cache/keyframes.json: what the optimised graph knows of each keyframe
// when the reconstruction ends, so that later commands (`query`'s object
// boxes, docs/detection.md) can put a keyframe's cached depth into the world
// exactly as the export does (METHOD.md §6: X_w = H [D K^-1 (u, v, 1); 1]),
// without rebuilding the graph. Written by reconstruct's export, beside the
// per-submap cache whose depth and confidence it refers to.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/geometry/rigid.h"

namespace vggt_slam {

struct KeyframeGeometry {
  int keyframe_index = -1;
  std::string image_name;            // relative to the run's input
  std::filesystem::path image_path;  // absolute, at the time of the run
  int submap = -1;                   // regular submap of its cached frame
  int frame = -1;                    // frame within that submap
  int original_width = 0;            // size of the image file, pixels
  int original_height = 0;
  Eigen::Matrix4d world_from_node = Eigen::Matrix4d::Identity();  // H, SL(4)
  Rigid3d world_from_cam = Rigid3d::Identity();  // the exported camera
  Eigen::Matrix3d intrinsics = Eigen::Matrix3d::Identity();  // exported, grid
  // The submap's confidence threshold (METHOD.md §3): confident pixels
  // have confidence > this.
  float confidence_threshold = 0.0f;
};

// OUT/cache/keyframes.json
std::filesystem::path KeyframeGeometryPath(const std::filesystem::path& output);

// Writes atomically, numbers with round-trip precision.
void WriteKeyframeGeometry(const std::filesystem::path& path,
                           const std::vector<KeyframeGeometry>& keyframes);

// Throws InputError naming the file when it is missing (a reconstruction
// made before this file existed, or without its cache) or malformed.
std::vector<KeyframeGeometry> ReadKeyframeGeometry(
    const std::filesystem::path& path);

}  // namespace vggt_slam
