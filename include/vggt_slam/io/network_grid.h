// How an original image maps onto the network's input grid, and back.
//
// VGGT's loader in "crop" mode (METHOD.md §3, fixtures/vggt/README.md)
// resizes the image to the grid width, with the height scaled by the same
// factor and rounded half-to-even to a multiple of 14, then centre-crops the
// rows if that is taller than the grid. The resize maps continuous image
// coordinates linearly (pixel corners to pixel corners), and VGGT puts pixel
// centres at integer coordinates (its intrinsics have cx = W/2 in those
// coordinates), while COLMAP puts the centre of the upper-left pixel at
// (0.5, 0.5). Hence, for grid pixel (u, v):
//   x_original = (u + 0.5) / scale_x
//   y_original = (v + 0.5 + crop_top_px) / scale_y
// in COLMAP's convention.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

namespace vggt_slam {

struct NetworkGridMapping {
  int original_width = 0;
  int original_height = 0;
  int grid_width = 0;
  int grid_height = 0;
  int resized_height = 0;  // height after the resize, before the crop
  int crop_top_px = 0;     // rows removed above the grid
  double scale_x = 1.0;    // grid pixels per original pixel, horizontally
  double scale_y = 1.0;    // resized pixels per original pixel, vertically

  // Grid pixel (VGGT convention) -> original image point (COLMAP convention).
  Eigen::Vector2d GridToOriginal(const Eigen::Vector2d& uv_grid) const;
};

// The resized height crop-mode preprocessing gives an original image of this
// size for the given grid width: round(height * (grid_width / width) / 14) *
// 14 with Python's half-to-even rounding in float64.
int PreprocessedHeight(int original_width, int original_height, int grid_width);

// The mapping for a frame whose grid is `grid_width` x `grid_height`. A grid
// equal to the original size is the identity (a simulator may predict at the
// original resolution). Throws InputError naming `context` when the grid is
// neither that nor what crop-mode preprocessing gives for this original size.
NetworkGridMapping ComputeNetworkGridMapping(int original_width,
                                             int original_height,
                                             int grid_width,
                                             int grid_height,
                                             const std::string& context);

// COLMAP PINHOLE parameters (fx, fy, cx, cy) at the original resolution for
// grid intrinsics `intrinsics_grid` (VGGT convention). Skew is dropped
// (PINHOLE has none).
std::array<double, 4> PinholeAtOriginalResolution(
    const NetworkGridMapping& mapping, const Eigen::Matrix3d& intrinsics_grid);

// The inverse: grid intrinsics (VGGT convention, no skew) of a camera with
// COLMAP PINHOLE parameters `pinhole` (fx, fy, cx, cy) at the original
// resolution, u = x s_x - 1/2, v = y s_y - 1/2 - crop_top_px. The one home of
// the original -> grid intrinsics conversion (e.g. for known intrinsics).
Eigen::Matrix3d IntrinsicsOnGrid(const NetworkGridMapping& mapping,
                                 const std::array<double, 4>& pinhole);

// --intrinsics on the network grid of a frame: from original pixels (COLMAP
// convention) to grid pixels with centres at integers (IntrinsicsOnGrid).
Eigen::Matrix3d KnownIntrinsicsOnGrid(const std::array<double, 4>& intrinsics,
                                      int original_width,
                                      int original_height,
                                      int grid_width,
                                      int grid_height);

}  // namespace vggt_slam
