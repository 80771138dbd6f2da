// vggt-slam reconstruct: a folder of images in, a globally consistent
// reconstruction out (COLMAP model, dense PLY, trajectory, report). See
// docs/cli.md and docs/pipeline.md.
#include <iostream>
#include <string>

#include "cli.h"
#include "commands.h"
#include "export_flags.h"
#include "vggt_flags.h"
#include "vggt_slam/pipeline/reconstruct.h"
#include "vggt_slam/util/logging.h"

namespace vggt_slam::cli {

int RunReconstruct(int argc, char** argv) {
  auto app = MakeApp("reconstruct",
                     "Reconstruct a folder of images: keyframes, VGGT submaps, "
                     "SL(4) factor graph, loop closures; writes a COLMAP "
                     "model, a dense PLY, a TUM trajectory and report.json");
  ReconstructOptions options;
  ModelFlags model;
  std::string image_path;
  std::string output_path;
  std::string retrieval_model_path;
  std::string retrieval_model_config;
  int submap_size = options.submap_size;
  double min_disparity = options.keyframes.min_disparity_px;
  double conf_threshold = options.backend.conf_threshold_percent;
  int max_loops = options.retrieval.max_loops;
  double lc_threshold = options.retrieval.lc_threshold;
  double match_threshold = options.match_threshold;
  int match_layer = options.match_layer;
  std::string match_formula = MatchFormulaName(options.match_formula);
  int lc_rerank_topk = options.lc_rerank_topk;
  int export_loop_plots = 0;
  std::string salad_input = SaladInputName(options.salad_input);
  std::string alignment = "calib-scale";
  int max_image_count = 0;
  int image_stride = 1;
  std::string camera_model = "auto";
  std::string intrinsics;
  int resume = 0;
  bool quiet = false;
  bool verbose = false;
  std::string predictor = "vggt";
  std::string sim_dataset_path;
  std::string sim_dataset_format = "7scenes";
  std::string sim_noise = "vggt";
  uint64_t sim_seed = 0;

  app->add_option("--image_path",
                  image_path,
                  "Folder of images (sorted by the last number in the name), "
                  "or a TUM dataset folder with rgb.txt")
      ->required();
  app->add_option("--output_path",
                  output_path,
                  "Output folder: sparse/0, dense/points.ply, "
                  "trajectory_tum.txt, report.json, cache/")
      ->required();
  model.Add(*app);
  app->add_option("--retrieval_model_path",
                  retrieval_model_path,
                  "SALAD checkpoint for loop-closure retrieval [default: none, "
                  "loop closure off]");
  app->add_option("--retrieval_model_config",
                  retrieval_model_config,
                  "SALAD config JSON (models/configs/salad-*.json) [default: "
                  "built-in salad-dinov2-b14]");
  app->add_option("--export_loop_plots",
                  export_loop_plots,
                  "Write a match plot of every loop candidate under "
                  "OUT/loops/ (VGGT only): 0 or 1")
      ->check(CLI::Range(0, 1));
  app->add_option("--salad_input",
                  salad_input,
                  "What SALAD describes: vggt_crop (the VGGT-preprocessed "
                  "518-wide crop, as released) or original (the image)")
      ->check(CLI::IsMember({"vggt_crop", "original"}));
  app->add_option("--submap_size",
                  submap_size,
                  "New keyframes per submap (+1 overlap frame)")
      ->check(CLI::PositiveNumber);
  app->add_option("--min_disparity",
                  min_disparity,
                  "Mean optical-flow displacement that makes a keyframe, "
                  "pixels of the original images")
      ->check(CLI::PositiveNumber);
  app->add_option("--conf_threshold",
                  conf_threshold,
                  "Per-submap confidence percentile below which pixels are "
                  "not used")
      ->check(CLI::Range(0.0, 100.0));
  app->add_option("--max_loops",
                  max_loops,
                  "Loop-closure candidates verified per submap")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--lc_threshold",
                  lc_threshold,
                  "Retrieval: largest descriptor distance of a candidate")
      ->check(CLI::PositiveNumber);
  app->add_option("--match_threshold",
                  match_threshold,
                  "Verification: smallest match score of an accepted loop")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--match_layer",
                  match_layer,
                  "Global-attention block of the match score (0-based)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--match_formula",
                  match_formula,
                  "Match score: released (the authors' code, which the 0.85 "
                  "threshold was tuned on) or paper (the paper's equation)")
      ->check(CLI::IsMember({"released", "paper"}));
  app->add_option("--lc_rerank_topk",
                  lc_rerank_topk,
                  "Retrieval candidates scored with the match score per "
                  "loop; the best one is kept (1: no re-ranking)")
      ->check(CLI::PositiveNumber);
  app->add_option("--alignment",
                  alignment,
                  "Inter-submap alignment: calib-scale (VGGT-SLAM 2.0), sim3 "
                  "or sl4-points (VGGT-SLAM 1.0)")
      ->check(CLI::IsMember({"calib-scale", "sim3", "sl4-points"}));
  app->add_option("--max_image_count",
                  max_image_count,
                  "Use at most this many images, after --image_stride (0: "
                  "all)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--image_stride", image_stride, "Use every N-th image")
      ->check(CLI::PositiveNumber);
  app->add_option("--camera_model",
                  camera_model,
                  "auto (the network's intrinsics) or known (--intrinsics, "
                  "fixed in the inter edges and the output cameras)")
      ->check(CLI::IsMember({"auto", "known"}));
  app->add_option("--intrinsics",
                  intrinsics,
                  "fx,fy,cx,cy in pixels of the original images (COLMAP "
                  "convention), for --camera_model known");
  ExportFlags export_flags;
  AddExportFlags(*app, &options.exports, &export_flags);
  app->add_option("--resume",
                  resume,
                  "Continue the run in --output_path from its last cached "
                  "submap (same result as an uninterrupted run): 0 or 1")
      ->check(CLI::Range(0, 1));
  auto* quiet_flag =
      app->add_flag("--quiet", quiet, "Only warnings and errors");
  app->add_flag("--verbose", verbose, "Also log every keyframe and fallback")
      ->excludes(quiet_flag);
  // Testing: the submap simulator instead of the network (docs/cli.md).
  const std::string testing_group = "";
  app->add_option("--predictor", predictor, "vggt or sim (testing)")
      ->check(CLI::IsMember({"vggt", "sim"}))
      ->group(testing_group);
  app->add_option("--sim_dataset_path",
                  sim_dataset_path,
                  "RGB-D dataset the simulator predicts from (testing)")
      ->group(testing_group);
  app->add_option(
         "--sim_dataset_format", sim_dataset_format, "7scenes or tum (testing)")
      ->check(CLI::IsMember({"7scenes", "tum"}))
      ->group(testing_group);
  app->add_option("--sim_noise", sim_noise, "none or vggt (testing)")
      ->check(CLI::IsMember({"none", "vggt"}))
      ->group(testing_group);
  app->add_option("--sim_seed", sim_seed, "Noise seed (testing)")
      ->group(testing_group);
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  if (camera_model == "known" && intrinsics.empty()) {
    std::cerr << app->get_name()
              << ": --camera_model known needs --intrinsics fx,fy,cx,cy (see '"
              << app->get_name() << " -h')\n";
    return kExitUsage;
  }
  SetLogLevel(quiet     ? LogLevel::kQuiet
              : verbose ? LogLevel::kVerbose
                        : LogLevel::kNormal);
  return RunGuarded("reconstruct", [&] {
    options.image_path = image_path;
    options.output_path = output_path;
    options.input.image_stride = image_stride;
    options.input.max_image_count = max_image_count;
    options.keyframes.min_disparity_px = min_disparity;
    options.submap_size = submap_size;
    options.backend.conf_threshold_percent = conf_threshold;
    options.backend.alignment.method =
        ParseAlignmentMethod(alignment, "--alignment");
    options.retrieval.max_loops = max_loops;
    options.retrieval.lc_threshold = lc_threshold;
    options.match_threshold = match_threshold;
    options.match_layer = match_layer;
    options.match_formula = ParseMatchFormula(match_formula);
    options.lc_rerank_topk = lc_rerank_topk;
    options.export_loop_plots = export_loop_plots != 0;
    options.salad_input = ParseSaladInput(salad_input);
    options.camera_model = ParseCameraModel(camera_model);
    if (!intrinsics.empty()) options.intrinsics = ParseIntrinsics(intrinsics);
    ResolveExportFlags(export_flags, &options.exports);
    options.resume = resume != 0;
    options.predictor = ParsePredictorKind(predictor);
    options.vggt = model.Options();
    options.retrieval_model_path = retrieval_model_path;
    options.retrieval_model_config = retrieval_model_config;
    options.sim.dataset_path = sim_dataset_path;
    options.sim.dataset_format =
        ParseDatasetFormat(sim_dataset_format, "--sim_dataset_format");
    options.sim.noise = SimNoiseOptions::FromPreset(sim_noise, "--sim_noise");
    options.sim.seed = sim_seed;
    const ReconstructResult result = Reconstruct(options);
    std::cout << "reconstructed " << result.num_keyframes << " keyframes of "
              << result.num_images << " images in " << result.num_submaps
              << " submaps, " << result.num_loops_accepted << " of "
              << result.loops.size() << " loop candidates accepted; wrote "
              << (options.output_path / "report.json").string() << "\n";
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
