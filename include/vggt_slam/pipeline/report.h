// OUT/report.json of `vggt-slam reconstruct` (docs/pipeline.md lists every
// key): the options actually used, input and output counts, per-stage
// timings (total and per keyframe), every submap and every loop-closure
// candidate with its match score, memory, and the exported files.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/pipeline/reconstruct.h"

namespace vggt_slam {

// The log line of one submap: its keyframes, scale, confidence threshold,
// solve and every loop candidate with its outcome.
std::string SubmapLogLine(const SubmapSummary& summary,
                          const std::vector<LoopAttempt>& loops,
                          bool retrieval_on);

std::string ReconstructReportJson(const ReconstructOptions& options,
                                  const ReconstructResult& result);

// Writes ReconstructReportJson through WriteFileAtomically.
void WriteReconstructReport(const std::filesystem::path& path,
                            const ReconstructOptions& options,
                            const ReconstructResult& result);

// An earlier run, read back from its report.json (`--options_from`): its
// options exactly, and its model files. Throws InputError naming the file
// when it is not a reconstruct report of this version or an option is
// unknown or malformed.
struct RecordedRun {
  ReconstructOptions options;
  RecordedModels models;
};
RecordedRun ReadRecordedRun(const std::filesystem::path& report_path);

}  // namespace vggt_slam
