// `vggt-slam simulate`: simulated VGGT predictions (simulator.h) fed submap
// by submap into the back end's factor graph, which is optimised after every
// submap; the recovered keyframe trajectory and a report are written out.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/backend/submap_graph.h"
#include "vggt_slam/io/trajectory.h"
#include "vggt_slam/sim/scene.h"
#include "vggt_slam/sim/sequence.h"
#include "vggt_slam/sim/simulator.h"

namespace vggt_slam {

// What happened to one submap in the back end.
struct SimulatedSubmapRecord {
  int submap_index = -1;
  bool is_loop_closure = false;
  int num_frames = 0;
  double backend_time_s = 0.0;  // the whole Add call: edges, alignment, solve
  SolveSummary solve;
  // Alignment notes of its inter / loop edges (fallbacks, degeneracy).
  std::vector<std::string> notes;
  int num_degenerate_edges = 0;  // sl4-points found the overlap planar
};

struct SimulationResult {
  // Each keyframe once, camera-to-world, stamps of the keyframes (backend
  // global reconstruction, METHOD.md §6).
  Trajectory estimate;
  // The same keyframes' ground-truth poses.
  Trajectory groundtruth;
  int num_frames = 0;
  int num_keyframes = 0;
  int num_submaps = 0;      // regular submaps
  int num_loops_found = 0;  // ground-truth revisits the simulator offers
  int num_loops_added = 0;  // loop-closure submaps given to the back end
  int num_nodes = 0;
  int num_edges = 0;
  int num_degenerate_edges = 0;
  double final_cost = 0.0;  // TotalCost() after the last solve
  // Sim(3)-aligned keyframe ATE against `groundtruth` (RMSE, mean, max), m.
  double ate_rmse_m = 0.0;
  double ate_mean_m = 0.0;
  double ate_max_m = 0.0;
  std::vector<SimulatedSubmapRecord> submaps;  // in insertion order
};

// Feeds every regular submap of `simulator` (and, with `loop_closures`, the
// loop-closure pairs of each right after it) to a SubmapGraph built with
// `backend`. Throws InputError when the back end refuses a submap (e.g.
// sl4-points on a planar overlap under DegeneratePolicy::kError).
SimulationResult RunSimulation(const SubmapSimulator& simulator,
                               const BackendOptions& backend,
                               bool loop_closures);

struct SimulateOptions {
  // Input, exactly one of: a TUM trajectory (poses only: the scene is a
  // synthetic room around it) ...
  std::filesystem::path trajectory_path;
  // ... or an RGB-D dataset folder (real depth and images).
  std::filesystem::path dataset_path;
  DatasetFormat dataset_format = DatasetFormat::kSevenScenes;
  // Output folder: trajectory_tum.txt and report.json.
  std::filesystem::path output_path;
  // Replace the files of an existing non-empty output folder.
  bool overwrite = false;
  // Keyframes, submaps, noise, seed, loop search.
  SubmapSimulatorOptions simulator;
  // The synthetic room (trajectory input only).
  RoomOptions room;
  // Camera of the trajectory input: TUM's 640x480, f = 525 px.
  Eigen::Matrix3d trajectory_intrinsics = TumDefaultIntrinsics();
  int trajectory_image_width = 640;
  int trajectory_image_height = 480;
  // Back end (alignment method, sigma, solver).
  BackendOptions backend;
  // Add the simulator's loop-closure pairs to the graph.
  bool loop_closures = true;

  bool Check(std::string* why) const;
};

// Builds the sequence, runs RunSimulation and writes
// OUTPUT/trajectory_tum.txt (via WriteTumTrajectory) and OUTPUT/report.json
// (options, noise parameters, counts, loops, per-submap back-end time, final
// cost, ATE). Throws InputError for bad options or input, and when the
// output folder exists, is not empty and overwrite is false.
SimulationResult Simulate(const SimulateOptions& options);

}  // namespace vggt_slam
