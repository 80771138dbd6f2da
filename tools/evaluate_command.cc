// vggt-slam evaluate: ATE (and RPE) of an estimated trajectory against ground
// truth, with evo's numbers. See docs/cli.md.
#include <iostream>
#include <optional>
#include <string>

#include "cli.h"
#include "commands.h"
#include "vggt_slam/eval/evaluate.h"
#include "vggt_slam/eval/plot.h"
#include "vggt_slam/util/logging.h"

namespace vggt_slam::cli {

int RunEvaluate(int argc, char** argv) {
  auto app =
      MakeApp("evaluate",
              "Absolute trajectory error (and relative pose error) of an "
              "estimate against ground truth, identical to evo");
  std::string groundtruth_path;
  std::string estimate_path;
  std::string format = "tum";
  std::string groundtruth_format;
  std::string alignment = "sim3";
  std::string association = "evo";
  std::optional<double> max_time_diff_s;
  double time_offset_s = 0.0;
  std::optional<double> rpe_delta;
  std::string rpe_unit = "frames";
  std::string output_path;
  std::string plot_path;
  const CLI::IsMember formats({"tum", "kitti", "7scenes"});
  app->add_option("--groundtruth_path",
                  groundtruth_path,
                  "Ground-truth trajectory (file, or folder for 7scenes)")
      ->required();
  app->add_option("--estimate_path",
                  estimate_path,
                  "Estimated trajectory (file, or folder for 7scenes)")
      ->required();
  app->add_option(
         "--format",
         format,
         "Layout of both files: tum (t tx ty tz qx qy qz qw), kitti (12 "
         "numbers, paired by index) or 7scenes (frame-NNNNNN.pose.txt "
         "folder, stamps = frame numbers)")
      ->check(formats);
  app->add_option("--groundtruth_format",
                  groundtruth_format,
                  "Layout of the ground truth when it differs from --format "
                  "(e.g. 7scenes ground truth with a tum estimate)")
      ->check(formats);
  app->add_option("--alignment",
                  alignment,
                  "Umeyama alignment of the estimate onto the ground truth: "
                  "sim3, se3 or none")
      ->check(CLI::IsMember({"sim3", "se3", "none"}));
  app->add_option("--association",
                  association,
                  "Timestamp association: evo (nearest stamp, |dt| <= max) or "
                  "tum (associate.py: greedy one-to-one, |dt| < max)")
      ->check(CLI::IsMember({"evo", "tum"}));
  app->add_option("--max_time_diff",
                  max_time_diff_s,
                  "Largest |dt| in seconds for a pair [default: 0.01 for evo, "
                  "0.02 for tum]")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--time_offset",
                  time_offset_s,
                  "Seconds added to every estimate timestamp before "
                  "association");
  app->add_option("--rpe_delta",
                  rpe_delta,
                  "Also compute the RPE for this step (in --rpe_unit); off "
                  "when not given")
      ->check(CLI::PositiveNumber);
  app->add_option("--rpe_unit",
                  rpe_unit,
                  "Unit of --rpe_delta: frames (associated poses) or meters "
                  "(travelled path length)")
      ->check(CLI::IsMember({"frames", "meters"}));
  app->add_option("--output_path",
                  output_path,
                  "Write the statistics, alignment and options as JSON here");
  app->add_option("--plot_path",
                  plot_path,
                  "Write a PNG top view of ground truth and aligned estimate "
                  "here");
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  return RunGuarded("evaluate", [&] {
    EvaluationOptions options;
    options.estimate_format = ParseTrajectoryFormat(format);
    if (!groundtruth_format.empty()) {
      options.groundtruth_format = ParseTrajectoryFormat(groundtruth_format);
    }
    options.alignment = ParseTrajectoryAlignment(alignment);
    options.association = ParseAssociationMethod(association);
    options.max_time_diff_s = max_time_diff_s;
    options.time_offset_s = time_offset_s;
    options.rpe_delta = rpe_delta;
    options.rpe_unit = ParseRpeUnit(rpe_unit);
    const EvaluationResult result =
        EvaluateTrajectoryFiles(options, groundtruth_path, estimate_path);
    for (const std::string& warning : result.warnings) LogWarning(warning);
    std::cout << FormatEvaluationSummary(result, options);
    if (!output_path.empty()) {
      WriteEvaluationReport(output_path, result, options);
    }
    if (!plot_path.empty()) WriteTrajectoryPlot(plot_path, result, options);
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
