// vggt-slam simulate: simulated VGGT submaps from a ground-truth trajectory
// or an RGB-D dataset, through the back end. See docs/cli.md and
// docs/simulator.md.
#include <cstdio>
#include <iostream>
#include <string>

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
  std::string trajectory_path;
  std::string dataset_path;
  std::string dataset_format = "7scenes";
  std::string output_path;
  std::string noise = "none";
  uint64_t seed = 0;
  int submap_size = options.simulator.submap_size;
  std::string alignment = "calib-scale";
  int loop_closures = 1;
  int overwrite = 0;
  std::string keyframes = "auto";
  double min_translation_m = options.simulator.motion.min_translation_m;
  double min_rotation_deg = options.simulator.motion.min_rotation_deg;
  std::string on_degenerate = "error";
  auto* trajectory = app->add_option(
      "--trajectory_path",
      trajectory_path,
      "Ground-truth TUM trajectory (poses only: depth is ray-cast from a "
      "synthetic room around it)");
  auto* dataset = app->add_option(
      "--dataset_path",
      dataset_path,
      "RGB-D dataset folder (real depth maps, images and poses)");
  trajectory->excludes(dataset);
  app->add_option("--dataset_format",
                  dataset_format,
                  "Layout of --dataset_path: 7scenes or tum")
      ->check(CLI::IsMember({"7scenes", "tum"}));
  app->add_option("--output_path",
                  output_path,
                  "Output folder for trajectory_tum.txt and report.json")
      ->required();
  app->add_option("--noise", noise, "Error model preset: none or vggt")
      ->check(CLI::IsMember({"none", "vggt"}));
  app->add_option("--seed", seed, "Seed of every random draw of the noise");
  app->add_option("--submap_size",
                  submap_size,
                  "New keyframes per submap (the paper's TUM table uses 32)")
      ->check(CLI::PositiveNumber);
  app->add_option("--alignment",
                  alignment,
                  "Inter-submap alignment: calib-scale (VGGT-SLAM 2.0), sim3 "
                  "or sl4-points (VGGT-SLAM 1.0)")
      ->check(CLI::IsMember({"calib-scale", "sim3", "sl4-points"}));
  app->add_option(
         "--loop_closures",
         loop_closures,
         "Add the ground-truth revisits as loop-closure submaps: 0 or 1")
      ->check(CLI::Range(0, 1));
  app->add_option("--keyframes",
                  keyframes,
                  "Keyframe rule: auto (disparity with images, motion "
                  "otherwise), disparity, motion or all")
      ->check(CLI::IsMember({"auto", "disparity", "motion", "all"}));
  app->add_option("--min_translation_m",
                  min_translation_m,
                  "Motion rule: keyframe after this much translation, metres")
      ->check(CLI::PositiveNumber);
  app->add_option("--min_rotation_deg",
                  min_rotation_deg,
                  "Motion rule: keyframe after this much rotation, degrees")
      ->check(CLI::PositiveNumber);
  app->add_option("--on_degenerate",
                  on_degenerate,
                  "sl4-points on a planar overlap: error (stop with a message) "
                  "or use-estimate (keep the ill-posed estimate, as VGGT-SLAM "
                  "1.0 does, and count it in report.json)")
      ->check(CLI::IsMember({"error", "use-estimate"}));
  app->add_option("--overwrite",
                  overwrite,
                  "Replace the files of a non-empty --output_path: 0 or 1")
      ->check(CLI::Range(0, 1));
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  if (trajectory_path.empty() && dataset_path.empty()) {
    std::cerr << app->get_name()
              << ": give --trajectory_path or --dataset_path (see '"
              << app->get_name() << " -h')\n";
    return kExitUsage;
  }
  return RunGuarded("simulate", [&] {
    options.trajectory_path = trajectory_path;
    options.dataset_path = dataset_path;
    options.dataset_format =
        ParseDatasetFormat(dataset_format, "--dataset_format");
    options.output_path = output_path;
    options.overwrite = overwrite != 0;
    options.simulator.noise = SimNoiseOptions::FromPreset(noise, "--noise");
    options.simulator.seed = seed;
    options.simulator.submap_size = submap_size;
    options.simulator.keyframe_rule =
        keyframes == "disparity" ? KeyframeRule::kDisparity
        : keyframes == "motion"  ? KeyframeRule::kMotion
        : keyframes == "all"     ? KeyframeRule::kAll
                                 : KeyframeRule::kAuto;
    options.simulator.motion.min_translation_m = min_translation_m;
    options.simulator.motion.min_rotation_deg = min_rotation_deg;
    options.backend.alignment.method =
        ParseAlignmentMethod(alignment, "--alignment");
    options.backend.alignment.degenerate_policy =
        on_degenerate == "error" ? DegeneratePolicy::kError
                                 : DegeneratePolicy::kUseEstimate;
    options.loop_closures = loop_closures != 0;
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
