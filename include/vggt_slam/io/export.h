// The export step: turns a global reconstruction (one entry per keyframe)
// into the files users open in other tools (docs/outputs.md):
//
//   OUTPUT/sparse/0/{cameras,images,points3D}.{bin,txt}   COLMAP sparse model
//   OUTPUT/dense/points.ply                               dense point cloud
//   OUTPUT/trajectory_tum.txt or trajectory_kitti.txt     camera-to-world
//   OUTPUT/mvs/                                           COLMAP dense
//   workspace
//                                                         (export_mvs)
//
// The input is a plain io-level type so that the back end, the simulator and
// the pipeline can all fill it. The keyframes are streamed: one pass over
// them, in order, writes the dense points, the MVS maps and the sparse
// tracks (the points and tracks to unnamed scratch files in the output
// folder), so that memory holds only a window of keyframes, the small
// per-keyframe cameras, the sparse model (capped by max_sparse_points) and,
// with voxel_size > 0, the voxel grid. Every file is written through
// WriteFileAtomically and every folder (sparse/0, mvs) is assembled under a
// temporary name and renamed when complete, so a crash never leaves a model
// that looks valid but is half written.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "vggt_slam/geometry/rigid.h"
#include "vggt_slam/io/colmap_model.h"
#include "vggt_slam/io/dense_map.h"
#include "vggt_slam/io/network_grid.h"
#include "vggt_slam/io/trajectory.h"

namespace vggt_slam {

// One keyframe of the global reconstruction without its per-pixel maps:
// what every output needs of every keyframe, held for all of them (a few
// hundred bytes each) while the export runs. Pixel quantities live in the
// network's grid (e.g. 518 x 392) with pixel centres at integer coordinates,
// as VGGT predicts them.
struct ExportCamera {
  std::string image_name;  // relative to --image_path, no whitespace
  double timestamp_s = 0.0;
  int original_width = 0;  // size of the image file, pixels
  int original_height = 0;
  Rigid3d world_from_cam = Rigid3d::Identity();
  // K in grid pixels: upper triangular, K(2,2) = 1; skew is dropped from
  // the COLMAP cameras (PINHOLE).
  Eigen::Matrix3d intrinsics = Eigen::Matrix3d::Identity();
  // A pixel is confident when confidence > this (METHOD.md §3: the submap's
  // 25th percentile + 1e-6).
  float confidence_threshold = 0.0f;
};

// The per-pixel maps of one keyframe, in its grid.
struct ExportMaps {
  // Depth along the camera z axis in the reconstruction's scale, such that
  // world_from_cam * (depth(v,u) * K^-1 [u v 1]) is the reconstructed point;
  // height x width of the grid; <= 0 marks a pixel without depth.
  ImageF depth;
  ImageF confidence;  // same size
  // Grid colours, RGB interleaved row-major (height*width*3); may be empty
  // (points are then grey), required for export_mvs.
  std::vector<uint8_t> rgb;

  int width() const { return static_cast<int>(depth.cols()); }
  int height() const { return static_cast<int>(depth.rows()); }
};

// Each input keyframe once, in keyframe order. The maps are read on demand,
// so that the export's memory does not grow with the number of keyframes.
struct ExportInput {
  std::vector<ExportCamera> cameras;
  // The maps of keyframe `index` (into `cameras`). The export calls it once
  // per keyframe, in increasing order, one call at a time but on a thread
  // of its own (reading the next keyframe while one is processed), and
  // holds the maps of at most 2 * track_window_keyframes + 2 keyframes at a
  // time. What it throws propagates (and leaves no output behind).
  std::function<ExportMaps(size_t index)> load_maps;
};

struct ExportOptions {
  // --output_type: COLMAP model format, BIN or TXT.
  ColmapFormat output_type = ColmapFormat::kBinary;
  // --export_mvs: also write the COLMAP dense workspace OUTPUT/mvs/.
  bool export_mvs = false;
  // --voxel_size: voxel edge for down-sampling the dense PLY, in the
  // reconstruction's units (metres when metric); 0 keeps every point.
  double voxel_size = 0.0;
  // --max_sparse_points: cap on the sparse model's 3-D points.
  int max_sparse_points = 200000;
  // --single_camera: one shared PINHOLE camera (per-parameter median of the
  // keyframes' intrinsics) instead of one per keyframe.
  bool single_camera = false;
  // --trajectory_format: tum or kitti.
  TrajectoryFormat trajectory_format = TrajectoryFormat::kTum;
  // --overwrite: replace the outputs in a non-empty output folder.
  bool overwrite = false;

  // Spacing of the sparse seed pixels in the grid, pixels.
  int track_grid_step_px = 8;
  // A seed is linked to the keyframes at most this many keyframes away (the
  // default submap size, METHOD.md §3, so tracks span a submap).
  int track_window_keyframes = 16;
  // An observation is accepted when the keyframe's own depth at the
  // projected pixel agrees with the point's depth to this fraction. VGGT's
  // depth within a submap is consistent to about 1-2 % and the inter-submap
  // alignment adds a little more, while an occluding surface is typically
  // more than 10 % nearer; 3 % keeps the former and rejects the latter.
  double track_depth_tolerance = 0.03;
  // Normals of the MVS normal maps.
  NormalEstimationOptions normals;

  bool Check(std::string* why) const;
};

struct ExportSummary {
  size_t num_cameras = 0;
  size_t num_images = 0;
  size_t num_points3D = 0;
  size_t num_observations = 0;
  double mean_track_length = 0.0;
  double mean_reprojection_error_px = 0.0;
  size_t num_dense_points = 0;
  std::filesystem::path sparse_path;      // OUTPUT/sparse/0
  std::filesystem::path dense_ply_path;   // OUTPUT/dense/points.ply
  std::filesystem::path trajectory_path;  // OUTPUT/trajectory_<format>.txt
  std::filesystem::path mvs_path;         // OUTPUT/mvs, empty unless exported
};

// Throws InputError when `output` exists, is not empty and `overwrite` is
// false, or cannot be created or written. Callers check this before long
// computations; Export checks it again.
void CheckExportFolder(const std::filesystem::path& output, bool overwrite);

// Throws InputError naming the frame for anything in the cameras that the
// export cannot write: no keyframes, a non-finite or non-rigid pose,
// invalid intrinsics, names with whitespace or duplicates, or export_mvs
// with an image extension OpenCV cannot write. Export checks each keyframe's
// maps when it reads them (depth or confidence of the wrong size or
// non-finite, colours of the wrong size, a grid that does not match the
// original size, frames of different sizes with single_camera, export_mvs
// without colours) and throws InputError naming the frame.
void ValidateExportInput(const ExportInput& input,
                         const ExportOptions& options);

// The COLMAP sparse model of the export, in the original images'
// resolution, and (for the MVS workspace) the same model in grid
// coordinates with pixel centres at integers, as COLMAP's dense code
// expects. Seeds on a regular grid of confident pixels in each keyframe are
// projected into the keyframes within the window; an observation is kept
// when that keyframe's depth agrees (track_depth_tolerance) and its pixel is
// confident; tracks with fewer than two observations are dropped, and the
// first observation of a cell blocks new seeds there. Each 3-D point is the
// mean of its observations' back-projections; its error is its mean
// reprojection error in original-image pixels. Capped at max_sparse_points
// by uniform subsampling. Image ids are 1 + frame index. Streams the maps as
// Export does; the tracks go to an unnamed file in the system's temporary
// folder.
struct SparseExport {
  ColmapModel model;       // original resolution
  ColmapModel grid_model;  // grid resolution (MVS)
};
SparseExport BuildSparseExport(const ExportInput& input,
                               const ExportOptions& options);

// Writes every output into `output` (see the top of this file). Validates
// the options and the cameras first; every output is staged under a
// temporary name until the last keyframe has been read, so bad options, a
// bad camera or a bad keyframe's maps leave no output.
ExportSummary Export(const ExportInput& input,
                     const ExportOptions& options,
                     const std::filesystem::path& output);

}  // namespace vggt_slam
