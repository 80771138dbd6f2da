// vggt-slam simulate: simulated VGGT submaps from a ground-truth trajectory
// or an RGB-D dataset, through the back end. See docs/cli.md and
// docs/simulator.md.
#include <cstdio>
#include <iostream>
#include <string>

#include "backend_flags.h"
#include "cli.h"
#include "commands.h"
#include "vggt_slam/backend/alignment.h"
#include "vggt_slam/pipeline/simulate.h"

namespace vggt_slam::cli {

int RunSimulate(int argc, char** argv) {
  auto app = MakeApp("simulate",
                     "Simulated VGGT predictions from ground truth, aligned by "
                     "the back end; writes trajectory_tum.txt and report.json");
  SimulateOptions options;
  auto* trajectory = app->add_option(
      "--trajectory_path",
      options.trajectory_path,
      "Ground-truth TUM trajectory (poses only: depth is ray-cast from a "
      "synthetic room around it)");
  auto* dataset = app->add_option(
      "--dataset_path",
      options.dataset_path,
      "RGB-D dataset folder (real depth maps, images and poses)");
  trajectory->excludes(dataset);
  AddNamedOption(
      *app,
      "--dataset_format",
      &options.dataset_format,
      [](const std::string& name) {
        return ParseDatasetFormat(name, "--dataset_format");
      },
      DatasetFormatName,
      "Layout of --dataset_path: 7scenes or tum");
  app->add_option("--output_path",
                  options.output_path,
                  "Output folder for trajectory_tum.txt and report.json")
      ->required();
  AddNamedOption(
      *app,
      "--noise",
      &options.simulator.noise,
      [](const std::string& name) {
        return SimNoiseOptions::FromPreset(name, "--noise");
      },
      [](const SimNoiseOptions& noise) { return noise.preset; },
      "Error model preset: none or vggt");
  app->add_option("--seed",
                  options.simulator.seed,
                  "Seed of every random draw of the noise");
  app->add_option("--submap_size",
                  options.simulator.submap_size,
                  "New keyframes per submap (the paper's TUM table uses 32)")
      ->check(CLI::PositiveNumber);
  AddAlignmentFlag(*app, &options.backend);
  app->add_option(
      "--loop_closures",
      options.loop_closures,
      "Add the ground-truth revisits as loop-closure submaps: 0 or 1");
  AddNamedOption(*app,
                 "--keyframes",
                 &options.simulator.keyframe_rule,
                 ParseKeyframeRule,
                 KeyframeRuleName,
                 "Keyframe rule: auto (disparity with images, motion "
                 "otherwise), disparity, motion or all");
  app->add_option("--min_translation_m",
                  options.simulator.motion.min_translation_m,
                  "Motion rule: keyframe after this much translation, metres")
      ->check(CLI::PositiveNumber);
  app->add_option("--min_rotation_deg",
                  options.simulator.motion.min_rotation_deg,
                  "Motion rule: keyframe after this much rotation, degrees")
      ->check(CLI::PositiveNumber);
  AddNamedOption(*app,
                 "--on_degenerate",
                 &options.backend.alignment.degenerate_policy,
                 ParseDegeneratePolicy,
                 DegeneratePolicyName,
                 "sl4-points on a planar overlap: error (stop with a message) "
                 "or use-estimate (keep the ill-posed estimate, as VGGT-SLAM "
                 "1.0 does, and count it in report.json)");
  app->add_option("--overwrite",
                  options.overwrite,
                  "Replace the files of a non-empty --output_path: 0 or 1");
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  if (options.trajectory_path.empty() && options.dataset_path.empty()) {
    std::cerr << app->get_name()
              << ": give --trajectory_path or --dataset_path (see '"
              << app->get_name() << " -h')\n";
    return kExitUsage;
  }
  return RunGuarded("simulate", [&] {
    const SimulationResult result = Simulate(options);
    std::printf(
        "keyframes %d\nsubmaps %d\nloops %d\ndegenerate_edges %d\n"
        "final_cost %.9g\nate_sim3_rmse_m %.9g\n",
        result.num_keyframes,
        result.num_submaps,
        result.num_loops_added,
        result.num_degenerate_edges,
        result.final_cost,
        result.ate_rmse_m);
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
