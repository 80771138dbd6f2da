// Back-end flags shared by `reconstruct` and `simulate`, bound to the
// fields of BackendOptions.
#pragma once

#include <string>

#include "cli.h"
#include "vggt_slam/backend/submap_graph.h"

namespace vggt_slam::cli {

inline void AddAlignmentFlag(CLI::App& app, BackendOptions* options) {
  AddNamedOption(
      app,
      "--alignment",
      &options->alignment.method,
      [](const std::string& name) {
        return ParseAlignmentMethod(name, "--alignment");
      },
      AlignmentMethodName,
      "Inter-submap alignment: calib-scale (VGGT-SLAM 2.0), sim3 "
      "or sl4-points (VGGT-SLAM 1.0)");
}

}  // namespace vggt_slam::cli
