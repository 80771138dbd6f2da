// Top-view plot of an evaluation: ground truth and aligned estimate, the
// estimate coloured by its absolute error, drawn with OpenCV.
#pragma once

#include <filesystem>

#include "vggt_slam/eval/evaluate.h"

namespace vggt_slam {

struct TrajectoryPlotOptions {
  int width_px = 1280;  // image width
  int height_px = 960;  // image height
};

// Writes a PNG (through WriteFileAtomically) showing the associated
// ground-truth positions and the aligned estimate of `result` on the two
// world axes of largest extent, with equal scale on both axes, a metric grid
// with tick labels, a colour bar of the per-pose APE in metres, a legend and
// the RMSE in the title. Throws InputError when the file cannot be written.
void WriteTrajectoryPlot(const std::filesystem::path& path,
                         const EvaluationResult& result,
                         const EvaluationOptions& options,
                         const TrajectoryPlotOptions& plot_options = {});

}  // namespace vggt_slam
