#include "vggt_slam/pipeline/report.h"

#include <nlohmann/json.hpp>

#include "loop_attempt_json.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
using nlohmann::json;
namespace {

json SolveJson(const SolveSummary& solve) {
  return {{"solved", solve.solved},
          {"converged", solve.converged},
          {"iterations", solve.iterations},
          {"initial_cost", solve.initial_cost},
          {"final_cost", solve.final_cost},
          {"time_s", solve.time_s},
          {"termination", solve.termination}};
}

json OptionsJson(const ReconstructOptions& options) {
  const VggtOptions& vggt = options.vggt;
  json predictor = {{"kind", PredictorKindName(options.predictor)}};
  if (options.predictor == PredictorKind::kVggt) {
    predictor["model_path"] = vggt.model_path.string();
    predictor["model_config"] = vggt.model_config.string();
    predictor["device"] = ComputeDeviceName(vggt.device);
    predictor["precision"] = PrecisionName(vggt.precision);
    predictor["retrieval_model_path"] = options.retrieval_model_path.string();
    predictor["retrieval_model_config"] =
        options.retrieval_model_config.string();
  } else {
    predictor["sim_dataset_path"] = options.sim.dataset_path.string();
    predictor["sim_noise"] = options.sim.noise.preset;
    predictor["sim_seed"] = options.sim.seed;
  }
  return {
      {"image_path", options.image_path.string()},
      {"output_path", options.output_path.string()},
      {"image_stride", options.input.image_stride},
      {"max_image_count", options.input.max_image_count},
      {"min_disparity", options.keyframes.min_disparity_px},
      {"submap_size", options.submap_size},
      {"conf_threshold", options.backend.conf_threshold_percent},
      {"alignment", AlignmentMethodName(options.backend.alignment.method)},
      {"sigma", options.backend.sigma},
      {"max_loops", options.retrieval.max_loops},
      {"lc_threshold", options.retrieval.lc_threshold},
      {"match_threshold", options.match_threshold},
      {"match_layer", options.match_layer},
      {"match_formula", MatchFormulaName(options.match_formula)},
      {"lc_rerank_topk", options.lc_rerank_topk},
      {"export_loop_plots", options.export_loop_plots},
      {"salad_input", SaladInputName(options.salad_input)},
      {"camera_model", CameraModelName(options.camera_model)},
      {"intrinsics",
       options.camera_model == CameraModel::kKnown ? json(options.intrinsics)
                                                   : json(nullptr)},
      {"output_type", ColmapFormatName(options.exports.output_type)},
      {"export_mvs", options.exports.export_mvs},
      {"voxel_size", options.exports.voxel_size},
      {"overwrite", options.exports.overwrite},
      {"resume", options.resume},
      {"predictor", predictor}};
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
      {"cache", timings.cache_s},
      {"export", timings.export_s},
      {"total", timings.total_s}};
  json total = json::object();
  json per_keyframe = json::object();
  for (const auto& [name, seconds] : stages) {
    total[name] = seconds;
    per_keyframe[name] = num_keyframes > 0 ? seconds / num_keyframes : 0.0;
  }
  return {{"total_s", total}, {"per_keyframe_s", per_keyframe}};
}

}  // namespace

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
  const ExportSummary& exports = result.exports;
  const json report = {
      {"format", "vggt-slam-reconstruct-report/1"},
      {"options", OptionsJson(options)},
      {"predictor", result.predictor},
      {"retrieval", result.retrieval},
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

}  // namespace vggt_slam
