#include "run_plan.h"

#include <nlohmann/json.hpp>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

constexpr const char* kPlanFormat = "vggt-slam-plan/1";

[[noreturn]] void ThrowBadPlan(const fs::path& path, const std::string& what) {
  VGGT_SLAM_THROW_INPUT("run plan " << path.string() << " is unusable (" << what
                                    << "); run --stage plan again with "
                                       "--overwrite 1");
}

}  // namespace

fs::path RunPlanPath(const fs::path& cache_dir) {
  return cache_dir / "plan.json";
}

void WriteRunPlan(const fs::path& path, const RunPlan& plan) {
  json keyframes = json::array();
  for (const KeyframeInfo& info : plan.keyframes) {
    keyframes.push_back({{"input_index", info.input_index},
                         {"name", info.name},
                         {"path", fs::absolute(info.path).string()},
                         {"timestamp_s", info.timestamp_s},
                         {"width", info.width},
                         {"height", info.height}});
  }
  const int num_submaps = static_cast<int>(plan.submaps.size());
  const json stages = {{{"stage", "predict"},
                        {"submaps", num_submaps},
                        {"needs", "plan"},
                        {"writes", "submap_NNNNNN.safetensors"}},
                       {{"stage", "verify"},
                        {"submaps", num_submaps},
                        {"needs",
                         "predict, every submap (candidates come from the "
                         "descriptors of all earlier submaps)"},
                        {"writes", "loops_NNNNNN.safetensors"}},
                       {{"stage", "finish"},
                        {"needs", "verify, every submap"},
                        {"writes", "the outputs and report.json"}}};
  const json out = {
      {"format", kPlanFormat},
      {"num_keyframes", plan.keyframes.size()},
      {"num_submaps", num_submaps},
      {"stages", stages},
      {"input",
       {{"num_listed", plan.num_listed},
        {"num_images", plan.num_images},
        {"num_non_images", plan.num_non_images},
        {"video",
         {{"path", plan.video.path.string()},
          {"fps", plan.video.fps},
          {"announced_frames", plan.video.announced_frames},
          {"frames_decoded", plan.video.frames_decoded},
          {"ended_early", plan.video.ended_early},
          {"last_good_frame", plan.video.last_good_frame},
          {"last_good_timestamp_s", plan.video.last_good_timestamp_s},
          {"warning", plan.video.warning}}}}},
      {"num_frames_read", plan.num_frames_read},
      {"unreadable", plan.unreadable},
      {"keyframes", keyframes},
      {"submaps", plan.submaps}};
  WriteFileAtomically(path,
                      [&](std::ostream& stream) { stream << out.dump(1); });
}

RunPlan ReadRunPlan(const fs::path& path) {
  if (!fs::is_regular_file(path)) {
    VGGT_SLAM_THROW_INPUT("no run plan " << path.string()
                                         << ": run --stage plan first");
  }
  const json in = json::parse(ReadTextFile(path), nullptr, false);
  if (in.is_discarded() || !in.is_object() ||
      in.value("format", "") != kPlanFormat) {
    ThrowBadPlan(path, "not a " + std::string(kPlanFormat) + " file");
  }
  RunPlan plan;
  try {
    for (const json& keyframe : in.at("keyframes")) {
      KeyframeInfo info;
      info.input_index = keyframe.at("input_index").get<int>();
      info.name = keyframe.at("name").get<std::string>();
      info.path = keyframe.at("path").get<std::string>();
      info.timestamp_s = keyframe.at("timestamp_s").get<double>();
      info.width = keyframe.at("width").get<int>();
      info.height = keyframe.at("height").get<int>();
      plan.keyframes.push_back(std::move(info));
    }
    plan.submaps = in.at("submaps").get<std::vector<std::vector<int>>>();
    const json& input = in.at("input");
    plan.num_listed = input.at("num_listed").get<int>();
    plan.num_images = input.at("num_images").get<int>();
    plan.num_non_images = input.at("num_non_images").get<int>();
    const json& video = input.at("video");
    plan.video.path = video.at("path").get<std::string>();
    plan.video.fps = video.at("fps").get<double>();
    plan.video.announced_frames = video.at("announced_frames").get<int>();
    plan.video.frames_decoded = video.at("frames_decoded").get<int>();
    plan.video.ended_early = video.at("ended_early").get<bool>();
    plan.video.last_good_frame = video.at("last_good_frame").get<int>();
    plan.video.last_good_timestamp_s =
        video.at("last_good_timestamp_s").get<double>();
    plan.video.warning = video.at("warning").get<std::string>();
    plan.num_frames_read = in.at("num_frames_read").get<int>();
    plan.unreadable = in.at("unreadable").get<std::vector<std::string>>();
  } catch (const json::exception& error) {
    ThrowBadPlan(path, error.what());
  }
  // Submap k + 1 starts on the last keyframe of submap k, and together they
  // hold every keyframe in order.
  int next = 0;
  for (size_t k = 0; k < plan.submaps.size(); ++k) {
    const std::vector<int>& submap = plan.submaps[k];
    bool ok = submap.size() >= 2 && submap.front() == (k == 0 ? 0 : next - 1);
    for (size_t f = 1; ok && f < submap.size(); ++f) {
      ok = submap[f] == submap[f - 1] + 1;
    }
    if (!ok) ThrowBadPlan(path, "submap " + std::to_string(k) + " is broken");
    next = submap.back() + 1;
  }
  if (next != static_cast<int>(plan.keyframes.size()) ||
      plan.keyframes.size() < 2) {
    ThrowBadPlan(path, "the submaps do not cover the keyframes");
  }
  return plan;
}

}  // namespace vggt_slam
