// VGGT behind the pipeline's SubmapPredictor interface (METHOD.md §3, §5).
//
// Each image is preprocessed alone in "crop" mode (width 518, height a
// multiple of 14, centre-cropped to 518). When the frames of one submap end up
// with different heights (images of different aspect ratios), they are padded
// with white to the tallest, top and bottom equally, as VGGT's reference
// loader does, and every frame's outputs are cropped back to its own grid
// (its principal point shifted by the padding), so that each frame keeps the
// grid io/network_grid.h expects for its image size. The outputs are passed
// on as the network gives them (rotations re-orthonormalised in double); the
// pipeline repairs odd values (reconstruct.h RepairPrediction).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "vggt_slam/frontend/submap_predictor.h"
#include "vggt_slam/nn/vggt.h"

namespace vggt_slam {

class VggtSubmapPredictor : public SubmapPredictor {
 public:
  // Loads the network (VggtPredictor). `match_layer` is the global block of
  // the match score, `match` its formula. Throws InputError for bad weights,
  // config or device, or a layer the network does not have.
  explicit VggtSubmapPredictor(const VggtOptions& options,
                               int match_layer = kDefaultMatchLayer,
                               const MatchScoreOptions& match = {});
  ~VggtSubmapPredictor() override;

  // From now on PredictLoopPair also writes the pair's match plot
  // (match_plot.h, decision at `match_threshold`) to
  // folder/kf<query>_kf<retrieved>.png, keyframe indices zero-padded to 6
  // digits. The folder is created at the first plot (PredictLoopPair throws
  // InputError when it cannot be).
  void EnableLoopPlots(const std::filesystem::path& folder,
                       double match_threshold);

  std::string Describe() const override;
  // The checkpoint loaded (the config's default when none was given).
  const std::filesystem::path& weights_path() const;
  // The settings "auto" left to the machine, as resolved: vggt.device,
  // vggt.precision, vggt.heads_precision (fp32 or the precision) and
  // vggt.model_config (the config's name).
  std::vector<std::pair<std::string, std::string>> ResolvedSettings() const;
  SubmapPrediction PredictSubmap(
      const std::vector<const KeyframeImage*>& frames,
      int submap_index,
      bool is_loop_closure,
      PredictorTiming* timing) override;
  double MatchScore(const KeyframeImage& query,
                    const KeyframeImage& retrieved,
                    PredictorTiming* timing) override;
  LoopPairPrediction PredictLoopPair(const KeyframeImage& query,
                                     const KeyframeImage& retrieved,
                                     int submap_index,
                                     PredictorTiming* timing) override;

 private:
  std::unique_ptr<VggtPredictor> predictor_;
  int match_layer_;
  MatchScoreOptions match_;
  std::filesystem::path loop_plot_folder_;  // empty: no plots
  double plot_threshold_ = 0.85;
};

}  // namespace vggt_slam
