// The plan of a staged reconstruct run, OUT/cache/plan.json (stages.h):
// the keyframes chosen and the regular submaps they form, fixed by the plan
// stage before any network runs, so that every later task knows its work.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "keyframe_store.h"

namespace vggt_slam {

struct RunPlan {
  std::vector<KeyframeInfo> keyframes;
  // The keyframe indices of every regular submap (submap_assembler.h).
  std::vector<std::vector<int>> submaps;
  // What the report says about the input, as the plan stage read it.
  int num_listed = 0;
  int num_images = 0;
  int num_non_images = 0;
  VideoSummary video;
  int num_frames_read = 0;
  std::vector<std::string> unreadable;  // "file: reason"
};

std::filesystem::path RunPlanPath(const std::filesystem::path& cache_dir);

// Writes atomically; the file also states which stage needs which (the
// stages' dependencies), for people and schedulers reading it.
void WriteRunPlan(const std::filesystem::path& path, const RunPlan& plan);

// Throws InputError naming the file when it is missing ("run --stage plan
// first") or malformed, or when its submaps do not cover its keyframes.
RunPlan ReadRunPlan(const std::filesystem::path& path);

}  // namespace vggt_slam
