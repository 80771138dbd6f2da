#include "vggt_slam/pipeline/simulate.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "vggt_slam/backend/reconstruction.h"
#include "vggt_slam/eval/metrics.h"
#include "vggt_slam/pipeline/options_json.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/progress.h"

namespace vggt_slam {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

SimulatedSubmapRecord RecordOf(const SubmapGraph& graph,
                               const SubmapUpdate& update,
                               const SubmapPrediction& prediction) {
  SimulatedSubmapRecord record;
  record.submap_index = update.submap_index;
  record.is_loop_closure = prediction.is_loop_closure;
  record.num_frames = static_cast<int>(prediction.frames.size());
  record.backend_time_s = update.total_time_s;
  record.solve = update.solve;
  for (int id : update.new_edges) {
    const GraphEdge& edge = graph.edge(id);
    if (edge.kind == EdgeKind::kIntra) continue;
    if (edge.alignment.degenerate) ++record.num_degenerate_edges;
    if (!edge.alignment.note.empty())
      record.notes.push_back(edge.alignment.note);
  }
  return record;
}

void ComputeAte(SimulationResult* result) {
  const size_t count = result->estimate.size();
  Eigen::Matrix3Xd estimate(3, count);
  Eigen::Matrix3Xd groundtruth(3, count);
  for (size_t i = 0; i < count; ++i) {
    estimate.col(i) = result->estimate.world_from_cam[i].translation();
    groundtruth.col(i) = result->groundtruth.world_from_cam[i].translation();
  }
  const AbsoluteTrajectoryError ate = ComputeAbsoluteTrajectoryError(
      estimate,
      groundtruth,
      EstimateSimilarity(estimate, groundtruth, true, "simulation ATE"));
  result->ate_rmse_m = ate.stats.rmse;
  result->ate_mean_m = ate.stats.mean;
  result->ate_max_m = ate.stats.max;
}

// What the simulation ran on: the source and the network grid it predicts.
json InputJson(const SimSequence& sequence) {
  const Eigen::Matrix3d& k = sequence.grid_intrinsics();
  return {{"source", sequence.source()},
          {"grid",
           {{"width", sequence.grid().width},
            {"height", sequence.grid().height},
            {"fx", k(0, 0)},
            {"fy", k(1, 1)},
            {"cx", k(0, 2)},
            {"cy", k(1, 2)}}}};
}

json ReportJson(const SimulateOptions& options,
                const SimSequence& sequence,
                const SubmapSimulator& simulator,
                const SimulationResult& result) {
  json loops = json::array();
  for (const SimLoop& loop : simulator.loops()) {
    loops.push_back(
        {{"query_submap", loop.query_submap},
         {"query_frame", loop.query_frame},
         {"query_keyframe", loop.query_keyframe},
         {"query_timestamp_s",
          sequence.frame(simulator.keyframes()[loop.query_keyframe])
              .timestamp_s},
         {"retrieved_submap", loop.retrieved_submap},
         {"retrieved_frame", loop.retrieved_frame},
         {"retrieved_keyframe", loop.retrieved_keyframe},
         {"retrieved_timestamp_s",
          sequence.frame(simulator.keyframes()[loop.retrieved_keyframe])
              .timestamp_s},
         {"distance_m", loop.distance_m},
         {"angle_deg", loop.angle_deg},
         {"view_overlap", loop.view_overlap}});
  }
  json submaps = json::array();
  std::vector<double> regular_times;
  for (const SimulatedSubmapRecord& record : result.submaps) {
    if (!record.is_loop_closure) regular_times.push_back(record.backend_time_s);
    submaps.push_back({{"submap_index", record.submap_index},
                       {"is_loop_closure", record.is_loop_closure},
                       {"num_frames", record.num_frames},
                       {"backend_time_s", record.backend_time_s},
                       {"solved", record.solve.solved},
                       {"converged", record.solve.converged},
                       {"iterations", record.solve.iterations},
                       {"initial_cost", record.solve.initial_cost},
                       {"final_cost", record.solve.final_cost},
                       {"solve_time_s", record.solve.time_s},
                       {"termination", record.solve.termination},
                       {"num_degenerate_edges", record.num_degenerate_edges},
                       {"notes", record.notes}});
  }
  double total_time = 0.0;
  for (const SimulatedSubmapRecord& record : result.submaps) {
    total_time += record.backend_time_s;
  }
  return {{"options", ToJson(options)},
          {"input", InputJson(sequence)},
          {"counts",
           {{"frames", result.num_frames},
            {"skipped_frames", sequence.num_skipped_frames()},
            {"keyframes", result.num_keyframes},
            {"submaps", result.num_submaps},
            {"loops_found", result.num_loops_found},
            {"loops_added", result.num_loops_added},
            {"nodes", result.num_nodes},
            {"edges", result.num_edges},
            {"degenerate_edges", result.num_degenerate_edges}}},
          {"final_cost", result.final_cost},
          {"backend_time_s", total_time},
          {"ate_sim3_m",
           {{"rmse", result.ate_rmse_m},
            {"mean", result.ate_mean_m},
            {"max", result.ate_max_m},
            {"pairs", result.estimate.size()}}},
          {"loops", loops},
          {"submaps", submaps}};
}

}  // namespace

SimulationResult RunSimulation(const SubmapSimulator& simulator,
                               const BackendOptions& backend,
                               bool loop_closures) {
  const SimSequence& sequence = simulator.sequence();
  SubmapGraph graph(backend);
  SimulationResult result;
  result.num_frames = static_cast<int>(sequence.size());
  result.num_keyframes = static_cast<int>(simulator.keyframes().size());
  result.num_submaps = simulator.num_submaps();
  result.num_loops_found = static_cast<int>(simulator.loops().size());
  ProgressBar progress("simulate", simulator.num_submaps());
  for (int s = 0; s < simulator.num_submaps(); ++s) {
    const SubmapPrediction prediction = simulator.MakeSubmap(s);
    const SubmapUpdate update = graph.AddSubmap(prediction);
    result.submaps.push_back(RecordOf(graph, update, prediction));
    if (loop_closures) {
      for (int l : simulator.LoopsOfSubmap(s)) {
        const SimLoop& loop = simulator.loops()[l];
        const SubmapPrediction pair = simulator.MakeLoopSubmap(l);
        // The retrieved node's own prediction, rebuilt from its submap.
        const FramePrediction retrieved_frame =
            simulator.MakeFrame(loop.retrieved_submap, loop.retrieved_frame);
        const LoopLink query{graph.NodeOf(s, loop.query_frame),
                             &prediction.frames[loop.query_frame]};
        const LoopLink retrieved{
            graph.NodeOf(loop.retrieved_submap, loop.retrieved_frame),
            &retrieved_frame};
        const SubmapUpdate loop_update =
            graph.AddLoopClosureSubmap(pair, query, retrieved);
        result.submaps.push_back(RecordOf(graph, loop_update, pair));
        ++result.num_loops_added;
      }
    }
    progress.Update(s + 1, std::to_string(result.num_loops_added) + " loops");
  }
  progress.Finish();
  for (const SimulatedSubmapRecord& record : result.submaps) {
    result.num_degenerate_edges += record.num_degenerate_edges;
  }
  result.num_nodes = graph.num_nodes();
  result.num_edges = graph.num_edges();
  result.final_cost = graph.TotalCost();
  for (const KeyframeCamera& camera : KeyframeTrajectory(graph)) {
    const SimFrame& truth =
        sequence.frame(simulator.keyframes().at(camera.keyframe_index));
    result.estimate.timestamps_s.push_back(truth.timestamp_s);
    result.estimate.world_from_cam.push_back(camera.world_from_cam);
    result.groundtruth.timestamps_s.push_back(truth.timestamp_s);
    result.groundtruth.world_from_cam.push_back(truth.world_from_cam);
  }
  ComputeAte(&result);
  return result;
}

bool SimulateOptions::Check(std::string* why) const {
  if (trajectory_path.empty() == dataset_path.empty()) {
    if (why != nullptr) {
      *why = "give exactly one of --trajectory_path and --dataset_path (got " +
             std::string(trajectory_path.empty() ? "neither" : "both") + ")";
    }
    return false;
  }
  VGGT_SLAM_CHECK_OPTION(
      !output_path.empty(), output_path, "an output folder (not empty)");
  VGGT_SLAM_CHECK_NESTED_OPTIONS(simulator);
  if (!trajectory_path.empty()) {
    VGGT_SLAM_CHECK_NESTED_OPTIONS(room);
  }
  VGGT_SLAM_CHECK_NESTED_OPTIONS(backend);
  VGGT_SLAM_CHECK_OPTION(
      trajectory_image_width > 0, trajectory_image_width, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      trajectory_image_height > 0, trajectory_image_height, "> 0");
  return true;
}

SimulationResult Simulate(const SimulateOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("simulate: " << why);
  const fs::path& output = options.output_path;
  if (fs::exists(output)) {
    if (!fs::is_directory(output)) {
      VGGT_SLAM_THROW_INPUT(output.string()
                            << ": --output_path exists and is not a folder");
    }
    if (!fs::is_empty(output) && !options.overwrite) {
      VGGT_SLAM_THROW_INPUT(output.string()
                            << ": --output_path exists and is not empty; pass "
                               "--overwrite 1 to replace its files");
    }
  }
  std::unique_ptr<SimSequence> sequence;
  if (!options.trajectory_path.empty()) {
    RequireFile(options.trajectory_path, "--trajectory_path");
    ReadWarnings warnings;
    const Trajectory trajectory =
        ReadTumTrajectory(options.trajectory_path, &warnings);
    for (const std::string& warning : warnings) LogWarning(warning);
    const SyntheticScene scene =
        MakeRoomAroundTrajectory(trajectory.world_from_cam, options.room);
    sequence = std::make_unique<SimSequence>(
        SimSequence::FromTrajectory(trajectory,
                                    scene,
                                    options.trajectory_intrinsics,
                                    options.trajectory_image_width,
                                    options.trajectory_image_height));
  } else {
    sequence = std::make_unique<SimSequence>(
        SimSequence::FromDataset(options.dataset_path, options.dataset_format));
    if (sequence->num_skipped_frames() > 0) {
      LogWarning(std::to_string(sequence->num_skipped_frames()) +
                 " frame(s) without depth or ground truth were skipped");
    }
  }
  const SubmapSimulator simulator(*sequence, options.simulator);
  LogInfo("simulate: " + std::to_string(sequence->size()) + " frames, " +
          std::to_string(simulator.keyframes().size()) + " keyframes, " +
          std::to_string(simulator.num_submaps()) + " submaps, " +
          std::to_string(simulator.loops().size()) + " loop pairs");
  const SimulationResult result =
      RunSimulation(simulator, options.backend, options.loop_closures);
  CreateWritableDirectory(output);
  WriteTumTrajectory(output / "trajectory_tum.txt", result.estimate);
  const json report = ReportJson(options, *sequence, simulator, result);
  WriteFileAtomically(output / "report.json", [&](std::ostream& out) {
    out << report.dump(2) << '\n';
  });
  return result;
}

}  // namespace vggt_slam
