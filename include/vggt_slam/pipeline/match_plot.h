// A picture a person can judge a loop by (like the paper's Fig. 5): the two
// frames of a loop pair side by side with the match score's per-token map
// overlaid, a colour bar, and alpha with the accept/reject decision in the
// title (METHOD.md §5).
#pragma once

#include <filesystem>
#include <string>

#include "vggt_slam/nn/match_score.h"
#include "vggt_slam/nn/preprocess.h"

namespace vggt_slam {

struct MatchPlotOptions {
  int patch_size = 14;            // pixels per token of the network grid
  double match_threshold = 0.85;  // the accept/reject decision in the title
  double overlay_opacity = 0.55;  // weight of the colour map over the frame

  bool Check(std::string* why) const;
};

// Writes a PNG (atomically): `pair` (2 preprocessed frames [query,
// retrieved], as the network saw them) side by side, query on the left. With
// the released formula (score.ratio) the per-query ratio of image 2's patch
// tokens is drawn over the retrieved frame; with the paper's (score.gamma)
// the per-key gamma over the query frame. Turbo colour map from the map's
// minimum (blue) to its maximum (red), with a colour bar; the title gives
// alpha, the threshold and "accept" or "reject". `patch_start` is the number
// of camera/register tokens before the patches of a frame. Throws InputError
// when the map does not fit the frames' token grid or the file cannot be
// written.
void WriteMatchPlot(const std::filesystem::path& path,
                    const ImageBatch& pair,
                    const MatchScore& score,
                    int patch_start,
                    const MatchPlotOptions& options = {});

}  // namespace vggt_slam
