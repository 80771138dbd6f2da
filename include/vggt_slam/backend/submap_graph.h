// The factor graph of VGGT-SLAM 2.0 (METHOD.md §4-5) on SL(4), solved with
// Ceres' Levenberg-Marquardt after every submap.
//
// One node per keyframe occurrence: frame i of submap k is its own node (the
// overlap frame has two). Node H maps its camera's points to the world,
// X_w ~ H [X_i; 1]; node 0 is the identity and held constant. Edges a -> b
// carry a measurement Z of H_a^-1 H_b:
//  * intra (consecutive frames of a submap): Z = E_{i-1} E_i^-1;
//  * inter (overlap frame: previous submap's last frame -> new submap's first
//    frame): Z by AlignmentOptions::method (alignment.h);
//  * loop (a 2-frame loop-closure submap [query, retrieved]): its intra edge,
//    an inter edge query node -> LC frame 0 and one LC frame 1 -> retrieved
//    node.
// Initial values chain along the new edges (H_b = H_a Z), so a submap without
// a loop closure satisfies all its factors and is not re-solved. A loop
// closure re-solves exactly, but only the 2-edge-connected part of the graph
// that its edges close (edges on no cycle are satisfied at the optimum since
// every factor is invariant to a common left transform); everything hanging
// off that part follows it rigidly. Optimize() solves the whole graph.
//
// Usage:
//   SubmapGraph graph(options);
//   for (each submap) {
//     graph.AddSubmap(prediction);
//     if (loop) graph.AddLoopClosureSubmap(lc_prediction,
//                   {graph.NodeOf(k, query_frame), &query_frame_prediction},
//                   {graph.NodesOfKeyframe(retrieved_kf).front(),
//                    &retrieved_frame_prediction});
//   }
//   world_from_node = graph.WorldFromNode(id);
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/backend/alignment.h"
#include "vggt_slam/backend/sl4.h"
#include "vggt_slam/frontend/submap.h"

namespace vggt_slam {

// Error of a between factor, before division by sigma (METHOD.md §4).
enum class BetweenChart {
  kFirstOrder,  // Vee(Z^-1 H_a^-1 H_b - I), GTSAM's chart (default)
  kLog,         // Vee(Log(Z^-1 H_a^-1 H_b))
};
const char* BetweenChartName(BetweenChart chart);

// How the between factor's Jacobians are computed.
enum class JacobianMode {
  kAnalytic,  // closed form (default)
  kAutoDiff,  // Ceres' automatic differentiation: a slow reference kept for
              // the benchmark's comparison (first-order chart only)
};
// "analytic", "autodiff".
const char* JacobianModeName(JacobianMode mode);

// Which Levenberg-Marquardt implementation solves the graph.
enum class SolverEngine {
  // Ours on dense 15x15 blocks with a block-sparse Cholesky (default): the
  // same trust-region rules as Ceres' and the same optimum (test), 3-4x
  // faster per iteration on large loops (docs/backend.md).
  kBlockSparse,
  // Ceres' with SPARSE_NORMAL_CHOLESKY: the reference.
  kCeres,
};
const char* SolverEngineName(SolverEngine engine);

// Levenberg-Marquardt settings, mirroring GTSAM's LevenbergMarquardtParams
// defaults, which the authors used.
struct SolverOptions {
  // The implementation (both honour every setting below).
  SolverEngine engine = SolverEngine::kBlockSparse;
  // GTSAM maxIterations.
  int max_iterations = 100;
  // GTSAM relativeErrorTol: stop when the cost decreases by less than this
  // fraction (Ceres' function_tolerance).
  double relative_function_tolerance = 1e-5;
  // GTSAM absoluteErrorTol: stop when the cost decreases by less than this.
  double absolute_function_tolerance = 1e-5;
  // Ceres' parameter_tolerance (GTSAM has none): stop when a step is shorter
  // than this times |x| (all node parameters).
  double parameter_tolerance = 1e-8;
  // GTSAM lambdaInitial; Ceres' initial trust-region radius is 1/lambda.
  double initial_lambda = 1e-5;
  // A submap whose new factors have at most this cost (1/2 sum of squared
  // whitened errors) leaves the optimum unchanged and is not re-solved.
  double skip_cost_tolerance = 1e-10;
  // Ceres threads for Jacobian evaluation and the linear solver (the
  // block-sparse engine runs on the calling thread).
  int num_threads = 1;
  // Re-solve only the part of the graph that new edges close into cycles
  // (the same optimum, see SubmapGraph); false: the whole graph every time,
  // as GTSAM's batch optimiser does.
  bool restrict_to_cycles = true;

  bool Check(std::string* why) const;
};

struct BackendOptions {
  // Inter-edge measurements (calib-scale, sim3, sl4-points).
  AlignmentOptions alignment;
  // Lie algebra basis of the tangent coordinates and factor errors.
  Sl4Basis basis = Sl4Basis::kOrthonormal;
  // Between-factor error.
  BetweenChart chart = BetweenChart::kFirstOrder;
  // Between-factor Jacobians.
  JacobianMode jacobians = JacobianMode::kAnalytic;
  // Standard deviation of every between factor on all 15 axes (METHOD.md §4).
  double sigma = 0.05;
  // Per-submap confidence threshold percentile (METHOD.md §3).
  double conf_threshold_percent = 25.0;
  // Levenberg-Marquardt.
  SolverOptions solver;

  bool Check(std::string* why) const;
};

enum class EdgeKind {
  kIntra,  // consecutive frames of one submap (regular or loop closure)
  kInter,  // overlap between consecutive regular submaps
  kLoop,   // inter edge of a loop-closure submap
};
const char* EdgeKindName(EdgeKind kind);

struct GraphNode {
  int id = -1;
  int submap_index = -1;
  int frame_index = -1;  // index within its submap
  int keyframe_index = -1;
  bool in_loop_closure_submap = false;
  // Frame 0 of a regular submap after the first: the second copy of the
  // previous submap's last keyframe.
  bool is_overlap_copy = false;
  double timestamp_s = 0.0;
  std::string image_name;
  Eigen::Matrix3d intrinsics = Eigen::Matrix3d::Identity();  // K_i
  float confidence_threshold = 0.0f;  // its submap's (METHOD.md §3)
};

struct GraphEdge {
  int id = -1;
  int from_node = -1;  // a
  int to_node = -1;    // b
  EdgeKind kind = EdgeKind::kIntra;
  Eigen::Matrix4d measurement = Eigen::Matrix4d::Identity();  // Z ~ H_a^-1 H_b
  OverlapAlignment alignment;  // inter and loop edges only
};

// The outcome of one Levenberg-Marquardt run (or of its skipping).
struct SolveSummary {
  bool solved = false;  // false: skipped, the new factors were satisfied
  bool converged = false;
  int iterations = 0;
  // Nodes in the solved problem: a loop closure re-solves only the cycles
  // it closes (see SubmapGraph), Optimize() the whole graph.
  int num_nodes_optimized = 0;
  // 1/2 sum of squared whitened errors of the solved problem's factors
  // (TotalCost() gives the whole graph's).
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double time_s = 0.0;
  std::string termination;  // reason, e.g. "skipped: no new constraint"
};

// What adding one submap did.
struct SubmapUpdate {
  int submap_index = -1;
  std::vector<int> new_nodes;
  std::vector<int> new_edges;
  double alignment_time_s = 0.0;  // confidence threshold + inter edges
  double total_time_s = 0.0;      // everything in the Add call
  SolveSummary solve;
};

// An existing node that a loop-closure submap connects to, with that node's
// own prediction (from the submap that created it; used for the inter edge).
struct LoopLink {
  int node_id = -1;
  const FramePrediction* frame = nullptr;
};

class SubmapGraph {
 public:
  // Throws InputError when the options fail Check().
  explicit SubmapGraph(const BackendOptions& options = BackendOptions());
  ~SubmapGraph();
  SubmapGraph(SubmapGraph&&) noexcept;
  SubmapGraph& operator=(SubmapGraph&&) noexcept;
  SubmapGraph(const SubmapGraph&) = delete;
  SubmapGraph& operator=(const SubmapGraph&) = delete;

  // Submap indices are the predictions' submap_index (the running count of
  // Add calls when that is negative) and must be unique.
  //
  // Adds a regular submap: nodes for its frames, intra edges, the inter edge
  // from the previous regular submap's last node to its frame 0 (which must
  // be the same keyframe when keyframe indices are set), then solves. The
  // first submap needs >= 1 frame, later ones >= 2 (overlap + new). Throws
  // InputError naming submap and frame on bad input (non-finite or singular K,
  // non-rigid E, mismatched depth/confidence sizes, unusable overlap).
  SubmapUpdate AddSubmap(const SubmapPrediction& submap);

  // Adds a 2-frame loop-closure submap [query frame, retrieved frame]: two
  // nodes, their intra edge, the loop edges query.node -> LC frame 0 and
  // LC frame 1 -> retrieved.node, then solves. The links' keyframe indices
  // must match the LC frames' when set. Throws InputError as AddSubmap.
  SubmapUpdate AddLoopClosureSubmap(const SubmapPrediction& loop_submap,
                                    const LoopLink& query,
                                    const LoopLink& retrieved);

  // Runs Levenberg-Marquardt on the whole graph now (warm start).
  SolveSummary Optimize();

  int num_nodes() const;
  int num_edges() const;
  int num_submaps() const;  // regular and loop-closure
  const GraphNode& node(int id) const;
  const GraphEdge& edge(int id) const;
  // Node of frame `frame_index` of submap `submap_index`; throws InputError
  // when there is none.
  int NodeOf(int submap_index, int frame_index) const;
  // Nodes of a keyframe in regular submaps, oldest first (two for an overlap
  // frame); empty when unknown.
  std::vector<int> NodesOfKeyframe(int keyframe_index) const;
  // H of a node (unit determinant), the current estimate.
  Eigen::Matrix4d WorldFromNode(int id) const;
  // 1/2 sum over all factors of the squared whitened error at the current
  // estimate (Ceres' cost).
  double TotalCost() const;
  const BackendOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vggt_slam
