#include "vggt_slam/pipeline/report.h"

#include <nlohmann/json.hpp>

#include "loop_attempt_json.h"
#include "vggt_slam/pipeline/options_json.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
using nlohmann::json;
namespace {

constexpr const char* kReportFormat = "vggt-slam-reconstruct-report/2";

json SolveJson(const SolveSummary& solve) {
  return {{"solved", solve.solved},
          {"converged", solve.converged},
          {"iterations", solve.iterations},
          {"initial_cost", solve.initial_cost},
          {"final_cost", solve.final_cost},
          {"time_s", solve.time_s},
          {"termination", solve.termination}};
}

json ModelFilesJson(const std::vector<ModelFile>& files) {
  json list = json::array();
  for (const ModelFile& file : files) {
    list.push_back({{"role", file.role},
                    {"path", file.path.string()},
                    {"bytes", file.bytes},
                    {"sha256", file.sha256}});
  }
  return list;
}

json TimingsJson(const StageTimings& timings, int num_keyframes) {
  const std::pair<const char*, double> stages[] = {
      {"image_reading", timings.image_reading_s},
      {"keyframe_selection", timings.keyframe_selection_s},
      {"preprocessing", timings.preprocessing_s},
      {"network", timings.network_s},
      {"retrieval", timings.retrieval_s},
      {"verification", timings.verification_s},
      {"optimisation", timings.optimisation_s},
      {"semantic", timings.semantic_s},
      {"cache", timings.cache_s},
      {"export", timings.export_s},
      {"input_wait", timings.input_wait_s},
      {"input_wait_first", timings.first_input_wait_s},
      {"total", timings.total_s}};
  json total = json::object();
  json per_keyframe = json::object();
  for (const auto& [name, seconds] : stages) {
    total[name] = seconds;
    per_keyframe[name] = num_keyframes > 0 ? seconds / num_keyframes : 0.0;
  }
  return {{"total_s", total}, {"per_keyframe_s", per_keyframe}};
}

// What was read: the folder, or the video and where it ended.
json InputJson(const ReconstructOptions& options,
               const ReconstructResult& result) {
  const VideoSummary& video = result.video;
  if (video.path.empty()) {
    return {{"kind", "images"}, {"path", options.image_path.string()}};
  }
  return {{"kind", "video"},
          {"path", video.path.string()},
          {"fps", video.fps},
          {"announced_frames", video.announced_frames},
          {"frames_decoded", video.frames_decoded},
          {"ended_early", video.ended_early},
          {"last_good_frame", video.last_good_frame},
          {"last_good_timestamp_s", video.last_good_timestamp_s},
          {"warning", video.warning}};
}

}  // namespace

std::string SubmapLogLine(const SubmapSummary& summary,
                          const std::vector<LoopAttempt>& loops,
                          bool retrieval_on) {
  std::ostringstream line;
  line << "submap " << summary.submap_index
       << (summary.from_cache ? " (cached)" : "") << ": keyframes "
       << summary.first_keyframe << "-" << summary.last_keyframe << " ("
       << summary.num_frames << " frames), scale ";
  if (summary.submap_index == 0) {
    line << "- (first)";
  } else {
    line << FormatFixed(summary.scale, 4) << " [" << summary.scale_pixels
         << ", " << summary.scale_num_pixels << " px]";
  }
  line << ", conf > " << FormatFixed(summary.confidence_threshold, 3) << ", LM "
       << (summary.solve.solved
               ? std::to_string(summary.solve.iterations) + " it, cost " +
                     FormatScientific(summary.solve.initial_cost, 2) + " -> " +
                     FormatScientific(summary.solve.final_cost, 2)
               : std::string("skipped"));
  if (!retrieval_on) {
    line << ", no retrieval";
  } else if (loops.empty()) {
    line << ", no loop candidate";
  }
  size_t next_solve = 0;
  for (const LoopAttempt& loop : loops) {
    line << "; loop kf " << loop.query_keyframe << " -> kf "
         << loop.retrieved_keyframe << " (submap " << loop.retrieved_submap
         << ", d " << FormatFixed(loop.distance, 3) << ") alpha "
         << FormatFixed(loop.alpha, 3) << ": " << loop.outcome;
    if (loop.accepted && next_solve < summary.loop_solves.size()) {
      const SolveSummary& solve = summary.loop_solves[next_solve++];
      line << " (LM " << solve.iterations << " it, cost "
           << FormatScientific(solve.initial_cost, 2) << " -> "
           << FormatScientific(solve.final_cost, 2) << ")";
    }
  }
  return line.str();
}

std::string ReconstructReportJson(const ReconstructOptions& options,
                                  const ReconstructResult& result) {
  json submaps = json::array();
  for (const SubmapSummary& submap : result.submaps) {
    json loop_solves = json::array();
    for (const SolveSummary& solve : submap.loop_solves) {
      loop_solves.push_back(SolveJson(solve));
    }
    submaps.push_back(
        {{"submap_index", submap.submap_index},
         {"first_keyframe", submap.first_keyframe},
         {"last_keyframe", submap.last_keyframe},
         {"num_frames", submap.num_frames},
         {"from_cache", submap.from_cache},
         {"scale",
          submap.submap_index == 0 ? json(nullptr) : json(submap.scale)},
         {"scale_pixels", submap.scale_pixels},
         {"scale_num_pixels", submap.scale_num_pixels},
         {"confidence_threshold", submap.confidence_threshold},
         {"solve", SolveJson(submap.solve)},
         {"loop_solves", loop_solves},
         {"fallbacks", submap.fallbacks},
         {"predictor_s", submap.predictor_s},
         {"cache_bytes", submap.cache_bytes}});
  }
  const json loops = result.loops;
  json resolved = json::object();
  for (const auto& [key, value] : result.provenance.resolved) {
    resolved[key] = value;
  }
  const ExportSummary& exports = result.exports;
  const json report = {
      {"format", kReportFormat},
      {"options", ToJson(options)},
      {"resolved", resolved},
      {"model_files", ModelFilesJson(result.provenance.model_files)},
      {"predictor", result.predictor},
      {"retrieval", result.retrieval},
      {"semantic",
       result.semantic.model.empty()
           ? json(nullptr)
           : json{{"model", result.semantic.model},
                  {"model_id", result.semantic.model_id},
                  {"embeddings", result.semantic.num_embeddings},
                  {"path", result.semantic.path.string()}}},
      {"input", InputJson(options, result)},
      {"counts",
       {{"images_listed", result.num_listed},
        {"images", result.num_images},
        {"non_image_files", result.num_non_images},
        {"unreadable_images", result.unreadable.size()},
        {"frames_read", result.num_frames_read},
        {"keyframes", result.num_keyframes},
        {"submaps", result.num_submaps},
        {"resumed_submaps", result.num_resumed_submaps},
        {"loop_candidates", result.loops.size()},
        {"loops_accepted", result.num_loops_accepted},
        {"nodes", result.num_nodes},
        {"edges", result.num_edges}}},
      {"unreadable", result.unreadable},
      {"final_cost", result.final_cost},
      {"timings", TimingsJson(result.timings, result.num_keyframes)},
      {"memory",
       {{"peak_rss_bytes", result.peak_rss_bytes},
        {"peak_cuda_bytes", result.peak_cuda_bytes},
        {"cache_bytes", result.cache_bytes}}},
      {"submaps", submaps},
      {"loops", loops},
      {"outputs",
       {{"sparse", exports.sparse_path.string()},
        {"dense_ply", exports.dense_ply_path.string()},
        {"trajectory", exports.trajectory_path.string()},
        {"mvs", exports.mvs_path.string()},
        {"cameras", exports.num_cameras},
        {"images", exports.num_images},
        {"points3D", exports.num_points3D},
        {"observations", exports.num_observations},
        {"mean_track_length", exports.mean_track_length},
        {"mean_reprojection_error_px", exports.mean_reprojection_error_px},
        {"dense_points", exports.num_dense_points}}}};
  return report.dump(2) + "\n";
}

void WriteReconstructReport(const std::filesystem::path& path,
                            const ReconstructOptions& options,
                            const ReconstructResult& result) {
  const std::string text = ReconstructReportJson(options, result);
  WriteFileAtomically(path, [&](std::ostream& out) { out << text; });
}

RecordedRun ReadRecordedRun(const std::filesystem::path& report_path) {
  const std::string source = report_path.string();
  const json report = json::parse(ReadTextFile(report_path), nullptr, false);
  if (report.is_discarded() || !report.is_object()) {
    VGGT_SLAM_THROW_INPUT(source << " is not JSON; give the report.json of a "
                                    "vggt-slam reconstruct run");
  }
  if (report.value("format", "") != kReportFormat) {
    VGGT_SLAM_THROW_INPUT(source
                          << " has format " << report.value("format", "none")
                          << ", not " << kReportFormat
                          << " (a report.json of another command or version)");
  }
  RecordedRun run;
  run.options = ReconstructOptionsFromJson(report.at("options"), source);
  run.models.source = source;
  for (const json& file : report.value("model_files", json::array())) {
    ModelFile model;
    model.role = file.value("role", "");
    model.path = file.value("path", "");
    model.bytes = file.value("bytes", uint64_t{0});
    model.sha256 = file.value("sha256", "");
    run.models.files.push_back(std::move(model));
  }
  return run;
}

}  // namespace vggt_slam
