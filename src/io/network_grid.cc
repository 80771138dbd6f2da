#include "vggt_slam/io/network_grid.h"

#include <cmath>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/image.h"

namespace vggt_slam {

Eigen::Vector2d NetworkGridMapping::GridToOriginal(
    const Eigen::Vector2d& uv_grid) const {
  return {(uv_grid.x() + 0.5) / scale_x,
          (uv_grid.y() + 0.5 + crop_top_px) / scale_y};
}

int PreprocessedHeight(int original_width,
                       int original_height,
                       int grid_width) {
  return ResizedSideRoundedToMultiple(
      original_height, original_width, grid_width, 14);
}

NetworkGridMapping ComputeNetworkGridMapping(int original_width,
                                             int original_height,
                                             int grid_width,
                                             int grid_height,
                                             const std::string& context) {
  if (original_width <= 0 || original_height <= 0 || grid_width <= 0 ||
      grid_height <= 0) {
    VGGT_SLAM_THROW_INPUT(context << ": image size " << original_width << "x"
                                  << original_height << " and grid size "
                                  << grid_width << "x" << grid_height
                                  << " must be positive");
  }
  NetworkGridMapping mapping;
  mapping.original_width = original_width;
  mapping.original_height = original_height;
  mapping.grid_width = grid_width;
  mapping.grid_height = grid_height;
  if (grid_width == original_width && grid_height == original_height) {
    mapping.resized_height = original_height;
    return mapping;
  }
  const int resized_height =
      PreprocessedHeight(original_width, original_height, grid_width);
  // Crop mode only ever crops tall images to a square grid.
  const bool cropped =
      resized_height > grid_height && grid_height == grid_width;
  if (resized_height != grid_height && !cropped) {
    VGGT_SLAM_THROW_INPUT(
        context << ": a " << original_width << "x" << original_height
                << " image becomes " << grid_width << "x" << resized_height
                << " in the network's crop-mode preprocessing, not "
                << grid_width << "x" << grid_height
                << " (original size or grid size wrong?)");
  }
  mapping.resized_height = resized_height;
  mapping.crop_top_px = (resized_height - grid_height) / 2;
  mapping.scale_x =
      static_cast<double>(grid_width) / static_cast<double>(original_width);
  mapping.scale_y = static_cast<double>(resized_height) /
                    static_cast<double>(original_height);
  return mapping;
}

std::array<double, 4> PinholeAtOriginalResolution(
    const NetworkGridMapping& mapping, const Eigen::Matrix3d& intrinsics_grid) {
  const Eigen::Matrix3d& k = intrinsics_grid;
  return {k(0, 0) / mapping.scale_x,
          k(1, 1) / mapping.scale_y,
          (k(0, 2) + 0.5) / mapping.scale_x,
          (k(1, 2) + 0.5 + mapping.crop_top_px) / mapping.scale_y};
}

Eigen::Matrix3d IntrinsicsOnGrid(const NetworkGridMapping& mapping,
                                 const std::array<double, 4>& pinhole) {
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  k(0, 0) = pinhole[0] * mapping.scale_x;
  k(1, 1) = pinhole[1] * mapping.scale_y;
  k(0, 2) = pinhole[2] * mapping.scale_x - 0.5;
  k(1, 2) = pinhole[3] * mapping.scale_y - 0.5 - mapping.crop_top_px;
  return k;
}

Eigen::Matrix3d KnownIntrinsicsOnGrid(const std::array<double, 4>& intrinsics,
                                      int original_width,
                                      int original_height,
                                      int grid_width,
                                      int grid_height) {
  const NetworkGridMapping mapping = ComputeNetworkGridMapping(
      original_width, original_height, grid_width, grid_height, "--intrinsics");
  return IntrinsicsOnGrid(mapping, intrinsics);
}

}  // namespace vggt_slam
