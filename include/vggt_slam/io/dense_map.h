// COLMAP's dense-map files (depth and normal maps of a dense workspace,
// stereo/depth_maps/NAME.geometric.bin and stereo/normal_maps/...), and
// normals estimated from a depth map.
//
// File layout (COLMAP's mvs::Mat): the ASCII header "WIDTH&HEIGHT&CHANNELS&"
// followed by WIDTH*HEIGHT*CHANNELS little-endian float32 values, one plane
// per channel, each plane row-major: value(row, col, c) is at
// c*WIDTH*HEIGHT + row*WIDTH + col.
//
// COLMAP's dense code indexes maps at integer pixel coordinates against the
// camera's K (a depth at (row, col) lies on the ray K^-1 [col row 1]), i.e.
// with pixel centres at integers, like VGGT's grid.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

namespace vggt_slam {

// Row-major float image (rows = height), the same type as the front end's
// ImageF (frontend/submap.h), declared here because io sits below frontend.
using ImageF =
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct DenseMap {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<float> values;  // planar, see above

  float at(int row, int col, int channel = 0) const {
    return values[(static_cast<size_t>(channel) * height + row) * width + col];
  }
  float& at(int row, int col, int channel = 0) {
    return values[(static_cast<size_t>(channel) * height + row) * width + col];
  }
};

DenseMap DenseMapFromImage(const ImageF& image);  // one channel

// Writes through WriteFileAtomically.
void WriteColmapDenseMap(const std::filesystem::path& path,
                         const DenseMap& map);
// Throws InputError naming the file for a malformed header or short data.
DenseMap ReadColmapDenseMap(const std::filesystem::path& path);

struct NormalEstimationOptions {
  // Half baseline of the central differences, pixels: tangents are taken
  // between the points `step_px` to either side.
  int step_px = 2;
  // Radius of the box that averages the raw normals (noise suppression),
  // pixels; 0 disables it.
  int smoothing_radius_px = 3;
  // Neighbours whose depth differs from the centre's by more than this
  // fraction mark a depth edge; no normal is estimated across it.
  double max_relative_depth_jump = 0.1;

  bool Check(std::string* why) const;
};

// Unit normals in the camera frame (x right, y down, z forward), facing the
// camera (n . X < 0), as a 3-channel map; pixels with depth <= 0, without
// valid neighbours, or across a depth edge get (0, 0, 0). `intrinsics` maps
// camera points to grid pixels with centres at integers.
DenseMap NormalMapFromDepth(const ImageF& depth,
                            const Eigen::Matrix3d& intrinsics,
                            const NormalEstimationOptions& options);

}  // namespace vggt_slam
