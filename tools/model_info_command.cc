// vggt-slam model_info: validate a VGGT checkpoint and count its parameters.
// See docs/cli.md.
#include <iostream>
#include <string>

#include "cli.h"
#include "commands.h"
#include "vggt_slam/nn/vggt.h"

namespace vggt_slam::cli {

int RunModelInfo(int argc, char** argv) {
  auto app = MakeApp("model_info",
                     "Validate a VGGT checkpoint against a model config and "
                     "print its parameter counts per module");
  std::string model_path;
  std::string model_config;
  app->add_option("--model_path",
                  model_path,
                  "VGGT checkpoint (safetensors) [default: the config's "
                  "weights file in $VGGT_SLAM_HOME or ~/.cache/vggt-slam]");
  app->add_option("--model_config",
                  model_config,
                  "Model config JSON [default: built-in VGGT-1B]");
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  return RunGuarded("model_info", [&] {
    const VggtConfig config = LoadVggtConfigOrDefault(model_config);
    const auto path = ResolveVggtWeights(model_path, config);
    const CheckpointSummary summary = InspectVggtCheckpoint(config, path);
    std::cout << "checkpoint " << path.string() << "\n"
              << "config " << config.name << ": every expected tensor present "
              << "with the expected shape, nothing unexpected\n"
              << "dtypes " << summary.dtypes << "\n";
    for (const CheckpointSummary::Module& module : summary.modules) {
      std::cout << "module " << module.name << " " << module.num_parameters
                << " parameters in " << module.num_tensors << " tensors"
                << (module.used ? "" : " (not used, skipped when loading)")
                << "\n";
    }
    std::cout << "total " << summary.total_parameters << " parameters ("
              << summary.used_parameters << " used)\n";
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
