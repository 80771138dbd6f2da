// vggt-slam match_score: the loop-closure match score alpha of two images.
// See docs/cli.md.
#include <iostream>
#include <string>
#include <vector>

#include "cli.h"
#include "commands.h"
#include "vggt_flags.h"
#include "vggt_slam/io/image.h"
#include "vggt_slam/nn/vggt.h"
#include "vggt_slam/pipeline/match_plot.h"

namespace vggt_slam::cli {

int RunMatchScore(int argc, char** argv) {
  auto app = MakeApp("match_score",
                     "Loop-closure match score alpha of two images from "
                     "VGGT's global attention (METHOD.md section 5)");
  VggtOptions model;
  AddModelFlags(*app, &model);
  std::string image1;
  std::string image2;
  int layer = kDefaultMatchLayer;
  MatchScoreOptions options;
  std::string plot_path;
  MatchPlotOptions plot;
  app->add_option("--image1", image1, "Query image (frame 0)")->required();
  app->add_option("--image2", image2, "Retrieved image (frame 1)")->required();
  app->add_option("--layer",
                  layer,
                  "Global attention block (0-based) whose q/k are used")
      ->check(CLI::NonNegativeNumber);
  AddNamedOption(*app,
                 "--match_formula",
                 &options.formula,
                 ParseMatchFormula,
                 MatchFormulaName,
                 "released (the authors' code) or paper (the paper's "
                 "equation); METHOD.md section 5");
  app->add_option("--plot_path",
                  plot_path,
                  "Also write a PNG: both frames, the per-token map of the "
                  "score over the frame it belongs to, alpha and the decision");
  app->add_option("--match_threshold",
                  plot.match_threshold,
                  "Threshold of the accept/reject decision in the plot")
      ->check(CLI::NonNegativeNumber);
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  return RunGuarded("match_score", [&] {
    const ImageBatch pair =
        PreprocessImages({ReadImage(image1), ReadImage(image2)});
    const VggtPredictor predictor(model);
    const VggtPredictor::MatchResult result =
        predictor.Match(pair, layer, options);
    std::cout << "layer " << layer << "\n";
    std::cout << "formula " << MatchFormulaName(options.formula) << "\n";
    if (!plot_path.empty()) {
      plot.patch_size = predictor.config().patch_embed.patch_size;
      WriteMatchPlot(
          plot_path, pair, result.score, result.qk.patch_start, plot);
      std::cout << "plot " << plot_path << "\n";
    }
    std::cout.precision(17);
    std::cout << "alpha " << result.score.alpha << "\n";
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
