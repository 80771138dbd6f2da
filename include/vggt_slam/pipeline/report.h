// OUT/report.json of `vggt-slam reconstruct` (docs/pipeline.md lists every
// key): the options actually used, input and output counts, per-stage
// timings (total and per keyframe), every submap and every loop-closure
// candidate with its match score, memory, and the exported files.
#pragma once

#include <filesystem>
#include <string>

#include "vggt_slam/pipeline/reconstruct.h"

namespace vggt_slam {

std::string ReconstructReportJson(const ReconstructOptions& options,
                                  const ReconstructResult& result);

// Writes ReconstructReportJson through WriteFileAtomically.
void WriteReconstructReport(const std::filesystem::path& path,
                            const ReconstructOptions& options,
                            const ReconstructResult& result);

}  // namespace vggt_slam
