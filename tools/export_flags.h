// The export flags shared by `reconstruct` and `simulate` (docs/cli.md,
// "Export options"), so that both write the same layout from the same
// options:
//
//   ExportOptions export_options;
//   ExportFlags export_flags;
//   AddExportFlags(*app, &export_options, &export_flags);
//   ... cli::Parse ...
//   ResolveExportFlags(export_flags, &export_options);  // inside RunGuarded
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "vggt_slam/io/export.h"
#include "vggt_slam/io/trajectory.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam::cli {

// The flags whose values are names rather than the option's own type.
struct ExportFlags {
  std::string output_type = "BIN";
  std::string trajectory_format = "tum";
};

inline void AddExportFlags(CLI::App& app,
                           ExportOptions* options,
                           ExportFlags* flags) {
  app.add_option("--output_type",
                 flags->output_type,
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
  app.add_option("--trajectory_format",
                 flags->trajectory_format,
                 "trajectory file: tum (trajectory_tum.txt) or kitti "
                 "(trajectory_kitti.txt)");
  app.add_option("--overwrite",
                 options->overwrite,
                 "replace the outputs in a non-empty output folder (0/1)");
}

// Throws InputError naming the flag for a bad value.
inline void ResolveExportFlags(const ExportFlags& flags,
                               ExportOptions* options) {
  options->output_type = ParseColmapFormat(flags.output_type);
  options->trajectory_format = ParseTrajectoryFormat(flags.trajectory_format);
  std::string why;
  if (!options->Check(&why)) VGGT_SLAM_THROW_INPUT(why);
}

}  // namespace vggt_slam::cli
