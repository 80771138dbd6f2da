// vggt-slam reconstruct: a folder of images or a video in, a globally
// consistent reconstruction out (COLMAP model, dense PLY, trajectory, report).
// See docs/cli.md and docs/pipeline.md.
#include <array>
#include <iostream>
#include <optional>
#include <string>
#include <utility>

#include "backend_flags.h"
#include "cli.h"
#include "commands.h"
#include "export_flags.h"
#include "vggt_flags.h"
#include "vggt_slam/pipeline/reconstruct.h"
#include "vggt_slam/pipeline/report.h"
#include "vggt_slam/util/logging.h"

namespace vggt_slam::cli {

int RunReconstruct(int argc, char** argv) {
  auto app = MakeApp(
      "reconstruct",
      "Reconstruct a folder of images or a video: keyframes, VGGT submaps, "
      "SL(4) factor graph, loop closures; writes a COLMAP "
      "model, a dense PLY, a TUM trajectory and report.json");
  // Every flag writes into `options` (defaults from the library);
  // --options_from, defined first, is applied first, so the flags given
  // beside it override what it loads.
  ReconstructOptions options;
  StageOptions stage;
  std::optional<RecordedModels> recorded;
  bool quiet = false;
  bool verbose = false;

  app->add_option_function<std::string>(
      "--options_from",
      [&](const std::string& report) {
        try {
          RecordedRun run = ReadRecordedRun(report);
          options = std::move(run.options);
          // The rerun starts afresh; --resume 1 beside it continues it.
          options.resume = false;
          recorded = std::move(run.models);
        } catch (const InputError& error) {
          throw CLI::ValidationError("--options_from", error.what());
        }
      },
      "Rerun with exactly the options of an earlier run, from its "
      "OUT/report.json (flags given beside it override them; the model "
      "files must have the recorded SHA-256)");
  app->add_option("--image_path",
                  options.image_path,
                  "Folder of images (sorted by the last number in the name), "
                  "or a TUM dataset folder with rgb.txt [this or "
                  "--video_path required]");
  app->add_option("--video_path",
                  options.video_path,
                  "Video file (mp4, avi, mov, mkv) instead of --image_path; "
                  "keyframes are written to OUT/frames/frame_NNNNNN.png");
  app->add_option("--video_fps_stride",
                  options.input.video_fps_stride,
                  "Use every N-th frame of --video_path")
      ->check(CLI::PositiveNumber);
  app->add_option("--output_path",
                  options.output_path,
                  "Output folder: sparse/0, dense/points.ply, "
                  "trajectory_tum.txt, report.json, cache/ [required]");
  AddModelFlags(*app, &options.vggt);
  app->add_option("--retrieval_model_path",
                  options.retrieval_model_path,
                  "SALAD checkpoint for loop-closure retrieval [default: none, "
                  "loop closure off]");
  app->add_option("--retrieval_model_config",
                  options.retrieval_model_config,
                  "SALAD config JSON (models/configs/salad-*.json) [default: "
                  "built-in salad-dinov2-b14]");
  app->add_option("--semantic_model_path",
                  options.semantic_model_path,
                  "PE-Core CLIP checkpoint (PE-Core-*.pt or safetensors): "
                  "embed every keyframe into OUT/semantic/ for `vggt-slam "
                  "query` [default: none, no embeddings]");
  app->add_option("--semantic_model_config",
                  options.semantic_model_config,
                  "PE-Core config JSON (models/configs/pe-core-*.json) "
                  "[default: built-in pe-core-l14-336]");
  app->add_option("--export_loop_plots",
                  options.export_loop_plots,
                  "Write a match plot of every loop candidate under "
                  "OUT/loops/ (VGGT only): 0 or 1");
  AddNamedOption(*app,
                 "--salad_input",
                 &options.salad_input,
                 ParseSaladInput,
                 SaladInputName,
                 "What SALAD describes: vggt_crop (the VGGT-preprocessed "
                 "518-wide crop, as released) or original (the image)");
  app->add_option("--submap_size",
                  options.submap_size,
                  "New keyframes per submap (+1 overlap frame)")
      ->check(CLI::PositiveNumber);
  app->add_option("--min_disparity",
                  options.keyframes.min_disparity_px,
                  "Mean optical-flow displacement that makes a keyframe, "
                  "pixels of the original images")
      ->check(CLI::PositiveNumber);
  app->add_option("--conf_threshold",
                  options.backend.conf_threshold_percent,
                  "Per-submap confidence percentile below which pixels are "
                  "not used")
      ->check(CLI::Range(0.0, 100.0));
  app->add_option("--max_loops",
                  options.retrieval.max_loops,
                  "Loop-closure candidates verified per submap")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--lc_threshold",
                  options.retrieval.lc_threshold,
                  "Retrieval: largest descriptor distance of a candidate")
      ->check(CLI::PositiveNumber);
  app->add_option("--match_threshold",
                  options.match_threshold,
                  "Verification: smallest match score of an accepted loop")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--match_layer",
                  options.match_layer,
                  "Global-attention block of the match score (0-based)")
      ->check(CLI::NonNegativeNumber);
  AddNamedOption(*app,
                 "--match_formula",
                 &options.match_formula,
                 ParseMatchFormula,
                 MatchFormulaName,
                 "Match score: released (the authors' code, which the 0.85 "
                 "threshold was tuned on) or paper (the paper's equation)");
  app->add_option("--lc_rerank_topk",
                  options.lc_rerank_topk,
                  "Retrieval candidates scored with the match score per "
                  "loop; the best one is kept (1: no re-ranking)")
      ->check(CLI::PositiveNumber);
  AddAlignmentFlag(*app, &options.backend);
  app->add_option("--max_image_count",
                  options.input.max_image_count,
                  "Use at most this many images (video frames), after the "
                  "stride (0: all)")
      ->check(CLI::NonNegativeNumber);
  app->add_option(
         "--image_stride", options.input.image_stride, "Use every N-th image")
      ->check(CLI::PositiveNumber);
  AddNamedOption(*app,
                 "--camera_model",
                 &options.camera_model,
                 ParseCameraModel,
                 CameraModelName,
                 "auto (the network's intrinsics) or known (--intrinsics, "
                 "fixed in the inter edges and the output cameras)");
  AddNamedOption(
      *app,
      "--intrinsics",
      &options.intrinsics,
      ParseIntrinsics,
      [](const std::array<double, 4>&) { return ""; },
      "fx,fy,cx,cy in pixels of the original images (COLMAP "
      "convention), for --camera_model known");
  AddExportFlags(*app, &options.exports);
  app->add_option("--resume",
                  options.resume,
                  "Continue the run in --output_path from its last cached "
                  "submap (same result as an uninterrupted run): 0 or 1");
  app->add_option("--prefetch_submaps",
                  options.prefetch_submaps,
                  "Submaps decoded and keyframe-selected ahead of the network "
                  "on a thread of their own (0: one thread, sequential; the "
                  "result is the same)")
      ->check(CLI::Range(0, 64));
  app->add_option("--reading_threads",
                  options.reading_threads,
                  "Frames decoded and tracked at once by the keyframe "
                  "selection, ahead of its decisions (0: one per CPU core, at "
                  "most 8; the result is the same; each frame is tracked on "
                  "one thread)")
      ->check(CLI::Range(0, 256));
  AddNamedOption(*app,
                 "--stage",
                 &stage.stage,
                 ParseReconstructStage,
                 ReconstructStageName,
                 "all (one process), or one stage of a staged run through "
                 "OUT/cache (docs/cluster.md): plan (keyframes, submap plan), "
                 "predict (network + descriptors of --shard), verify (loop "
                 "candidates of --shard; needs every prediction), finish "
                 "(graph, exports, report; needs every verification)");
  AddNamedOption(
      *app,
      "--shard",
      &stage.shard,
      ParseShard,
      [](const Shard& shard) { return shard.Name(); },
      "I/N: the submaps k with k % N == I, for --stage predict "
      "and verify (a task of a shard another task runs exits "
      "with nothing to do)");
  auto* quiet_flag =
      app->add_flag("--quiet", quiet, "Only warnings and errors");
  app->add_flag("--verbose", verbose, "Also log every keyframe and fallback")
      ->excludes(quiet_flag);
  // Testing: the submap simulator instead of the network (docs/cli.md).
  const std::string testing_group = "";
  AddNamedOption(*app,
                 "--predictor",
                 &options.predictor,
                 ParsePredictorKind,
                 PredictorKindName,
                 "vggt or sim (testing)")
      ->group(testing_group);
  app->add_option("--sim_dataset_path",
                  options.sim.dataset_path,
                  "RGB-D dataset the simulator predicts from (testing)")
      ->group(testing_group);
  AddNamedOption(
      *app,
      "--sim_dataset_format",
      &options.sim.dataset_format,
      [](const std::string& name) {
        return ParseDatasetFormat(name, "--sim_dataset_format");
      },
      DatasetFormatName,
      "7scenes or tum (testing)")
      ->group(testing_group);
  // The network-like noise is what a test of the pipeline wants by default.
  options.sim.noise = SimNoiseOptions::Vggt();
  AddNamedOption(
      *app,
      "--sim_noise",
      &options.sim.noise,
      [](const std::string& name) {
        return SimNoiseOptions::FromPreset(name, "--sim_noise");
      },
      [](const SimNoiseOptions& noise) { return noise.preset; },
      "none or vggt (testing)")
      ->group(testing_group);
  app->add_option("--sim_seed", options.sim.seed, "Noise seed (testing)")
      ->group(testing_group);
  app->add_option("--sim_network_s",
                  options.sim.network_s,
                  "Seconds each simulated submap takes, standing in for a "
                  "GPU's network time (testing, benchmarks)")
      ->group(testing_group);
  app->add_option("--sim_video_frame_step",
                  options.sim.video_frame_step,
                  "Video frame N is dataset frame N*step (a video made from "
                  "the dataset; testing)")
      ->group(testing_group);
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  std::string why;
  if (!options.Check(&why) || !stage.Check(&why)) {
    std::cerr << app->get_name() << ": " << why << " (see '" << app->get_name()
              << " -h')\n";
    return kExitUsage;
  }
  SetLogLevel(quiet     ? LogLevel::kQuiet
              : verbose ? LogLevel::kVerbose
                        : LogLevel::kNormal);
  return RunGuarded("reconstruct", [&] {
    const ReconstructResult result =
        Reconstruct(options, stage, recorded ? &*recorded : nullptr);
    if (stage.stage != ReconstructStage::kAll &&
        stage.stage != ReconstructStage::kFinish) {
      std::cout << "reconstruct --stage " << ReconstructStageName(stage.stage);
      if (stage.stage != ReconstructStage::kPlan) {
        std::cout << " --shard " << stage.shard.Name();
      }
      std::cout << ": " << result.stage.num_computed << " submaps "
                << (stage.stage == ReconstructStage::kPlan ? "planned"
                                                           : "computed")
                << ", " << result.stage.num_cached << " already in "
                << (options.output_path / "cache").string();
      if (!result.stage.waited_for.empty()) {
        std::cout << " (after waiting for another task of this shard: "
                  << result.stage.waited_for << ")";
      }
      std::cout << "\n";
      return kExitOk;
    }
    std::cout << "reconstructed " << result.num_keyframes << " keyframes of "
              << result.num_images << " images in " << result.num_submaps
              << " submaps, " << result.num_loops_accepted << " of "
              << result.loops.size() << " loop candidates accepted; wrote "
              << (options.output_path / "report.json").string() << "\n";
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
