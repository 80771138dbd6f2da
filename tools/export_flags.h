// The export flags of `reconstruct` (docs/cli.md, "Export options"), bound to
// the fields of ExportOptions.
#pragma once

#include <CLI/CLI.hpp>

#include "cli.h"
#include "vggt_slam/io/export.h"
#include "vggt_slam/io/trajectory.h"

namespace vggt_slam::cli {

inline void AddExportFlags(CLI::App& app, ExportOptions* options) {
  AddNamedOption(app,
                 "--output_type",
                 &options->output_type,
                 ParseColmapFormat,
                 ColmapFormatName,
                 "COLMAP model format of OUTPUT/sparse/0: BIN or TXT");
  app.add_option("--export_mvs",
                 options->export_mvs,
                 "also write the COLMAP dense workspace OUTPUT/mvs (0/1)");
  app.add_option("--voxel_size",
                 options->voxel_size,
                 "voxel edge for down-sampling the dense PLY, in the "
                 "reconstruction's units; 0 keeps every point");
  app.add_option("--max_sparse_points",
                 options->max_sparse_points,
                 "cap on the sparse model's 3-D points");
  app.add_option("--single_camera",
                 options->single_camera,
                 "one shared PINHOLE camera for all images (0/1)");
  AddNamedOption(app,
                 "--trajectory_format",
                 &options->trajectory_format,
                 ParseTrajectoryFormat,
                 TrajectoryFormatName,
                 "trajectory file: tum (trajectory_tum.txt) or kitti "
                 "(trajectory_kitti.txt)");
  app.add_option("--overwrite",
                 options->overwrite,
                 "replace the outputs in a non-empty output folder (0/1)");
}

}  // namespace vggt_slam::cli
