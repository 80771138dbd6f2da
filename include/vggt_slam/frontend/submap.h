// What the network (or the simulator) predicts for one submap: the data that
// flows from the front end into the back end and the exports.
//
// Conventions (METHOD.md §3): frame 0 of a submap has cam_from_world = I;
// intrinsics are in pixels of the network's input grid (width x height, e.g.
// 518 x 392); depth is along the camera z axis in the submap's own (unknown)
// scale; point of pixel (u, v) in its camera: depth(v, u) * K^-1 [u v 1]^T,
// with pixel centres at integer coordinates as in VGGT.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "vggt_slam/geometry/rigid.h"

namespace vggt_slam {

// Row-major float image: rows = height, cols = width.
using ImageF =
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct FramePrediction {
  int keyframe_index = -1;   // index into the run's keyframe list
  std::string image_name;    // path relative to --image_path
  double timestamp_s = 0.0;  // from the file name (METHOD.md §6)
  Rigid3d cam_from_world = Rigid3d::Identity();              // E_i
  Eigen::Matrix3d intrinsics = Eigen::Matrix3d::Identity();  // K_i
  ImageF depth;       // D_i, height x width
  ImageF confidence;  // C_i, same size
  // Optional colours of the network input, height*width*3 RGB, row-major.
  std::vector<uint8_t> rgb;

  int width() const { return static_cast<int>(depth.cols()); }
  int height() const { return static_cast<int>(depth.rows()); }
};

struct SubmapPrediction {
  int submap_index = -1;
  bool is_loop_closure = false;
  // Regular submaps: frame 0 is the overlap frame (the previous submap's last
  // keyframe), except for the first submap. Loop-closure submaps: exactly
  // two frames [query frame, retrieved frame].
  std::vector<FramePrediction> frames;
};

// The submap's confidence threshold (METHOD.md §3): the `percent`-th
// percentile (numpy's default linear interpolation) of all confidence values
// of all its frames, plus 1e-6. A pixel is confident when C > threshold.
// Throws InputError naming the submap when it has no pixels or a confidence
// is not finite, or when percent is outside [0, 100].
float ConfidenceThreshold(const SubmapPrediction& submap, double percent);

// Point of pixel (u, v) in the frame's own camera: D(v, u) K^-1 [u v 1]^T.
Eigen::Vector3d PointInCamera(const FramePrediction& frame, int u, int v);

// Cleans a prediction in place so that nothing non-finite or degenerate
// reaches the back end: a non-finite depth or confidence becomes 0 (a pixel
// never used), a non-finite or non-positive focal length the grid width, a
// non-finite pose the previous frame's (frame 0: the identity). Appends one
// line per repair kind to `fallbacks`.
void RepairPrediction(SubmapPrediction* submap,
                      std::vector<std::string>* fallbacks);

}  // namespace vggt_slam
