#include "vggt_slam/backend/submap_graph.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "vggt_slam/backend/sl4.h"
#include "vggt_slam/geometry/rigid.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

constexpr int kWidth = 16;
constexpr int kHeight = 12;
constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d TrueIntrinsics() {
  Eigen::Matrix3d k;
  k << 20.0, 0.0, kWidth / 2.0, 0.0, 21.0, kHeight / 2.0, 0.0, 0.0, 1.0;
  return k;
}

// A closed loop: keyframe k on a circle of radius 2 m with height and
// orientation wobbles, the last keyframe next to the first.
Rigid3d TrueWorldFromCam(int keyframe, int num_keyframes) {
  const double angle = 2.0 * kPi * keyframe / num_keyframes;
  Rigid3d pose = Rigid3d::Identity();
  pose.translation() = Eigen::Vector3d(2.0 * std::cos(angle),
                                       2.0 * std::sin(angle),
                                       0.3 * std::sin(3.0 * angle));
  pose.linear() =
      (Eigen::AngleAxisd(angle + kPi / 2, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(0.2 * std::sin(2.0 * angle),
                         Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  return pose;
}

// A non-planar depth field per keyframe (metres) and a varying confidence.
float TrueDepth(int keyframe, int u, int v) {
  return static_cast<float>(
      2.0 + 0.3 * std::sin(0.5 * u + keyframe) * std::cos(0.4 * v) + 0.05 * u);
}

struct Scenario {
  int num_keyframes = 21;
  int submap_size = 4;         // new keyframes per submap
  double yaw_drift_rad = 0.0;  // per intra edge, accumulating
  std::function<double(int)> scale = [](int submap) {
    return 0.5 + 0.25 * (submap % 3);  // VGGT's arbitrary per-submap scale
  };
};

// What a perfect (or drifting) network would predict for the keyframes
// `keyframes` as one submap: E relative to the first frame, in the submap's
// scale, with depth in that scale.
SubmapPrediction Predict(const Scenario& scenario,
                         int submap_index,
                         const std::vector<int>& keyframes,
                         bool is_loop_closure,
                         double drift_rad) {
  SubmapPrediction submap;
  submap.submap_index = submap_index;
  submap.is_loop_closure = is_loop_closure;
  const double scale = scenario.scale(submap_index);
  const Rigid3d world_from_first =
      TrueWorldFromCam(keyframes.front(), scenario.num_keyframes);
  for (size_t i = 0; i < keyframes.size(); ++i) {
    const int keyframe = keyframes[i];
    FramePrediction frame;
    frame.keyframe_index = keyframe;
    frame.timestamp_s = keyframe;
    frame.image_name = std::to_string(keyframe) + ".png";
    frame.intrinsics = TrueIntrinsics();
    // first_from_cam, then a rotation error that grows along the submap.
    Rigid3d first_from_cam = world_from_first.inverse() *
                             TrueWorldFromCam(keyframe, scenario.num_keyframes);
    first_from_cam.linear() =
        Eigen::AngleAxisd(drift_rad * static_cast<double>(i),
                          Eigen::Vector3d::UnitY())
            .toRotationMatrix() *
        first_from_cam.linear();
    first_from_cam.translation() *= scale;
    frame.cam_from_world = first_from_cam.inverse();
    frame.depth.resize(kHeight, kWidth);
    frame.confidence.resize(kHeight, kWidth);
    for (int v = 0; v < kHeight; ++v) {
      for (int u = 0; u < kWidth; ++u) {
        frame.depth(v, u) =
            static_cast<float>(scale) * TrueDepth(keyframe, u, v);
        frame.confidence(v, u) = 1.0f + static_cast<float>((u + 2 * v) % 7);
      }
    }
    submap.frames.push_back(std::move(frame));
  }
  return submap;
}

// Regular submaps: [0..n-1], [n-1..2n-1], ... up to the last keyframe.
std::vector<SubmapPrediction> PredictChain(const Scenario& scenario) {
  std::vector<SubmapPrediction> submaps;
  int first = 0;
  while (first < scenario.num_keyframes - 1 || submaps.empty()) {
    std::vector<int> keyframes;
    const int count =
        submaps.empty() ? scenario.submap_size : scenario.submap_size + 1;
    for (int k = first; k < first + count && k < scenario.num_keyframes; ++k) {
      keyframes.push_back(k);
    }
    submaps.push_back(Predict(scenario,
                              static_cast<int>(submaps.size()),
                              keyframes,
                              false,
                              scenario.yaw_drift_rad));
    first = keyframes.back();
  }
  return submaps;
}

// RMSE of the camera centres (node of each keyframe's earliest copy) against
// the truth after the best similarity, as evo's ATE with Sim(3) alignment.
double CentreAte(const SubmapGraph& graph, const Scenario& scenario) {
  Eigen::Matrix3Xd estimate(3, scenario.num_keyframes);
  Eigen::Matrix3Xd truth(3, scenario.num_keyframes);
  for (int k = 0; k < scenario.num_keyframes; ++k) {
    const int node = graph.NodesOfKeyframe(k).front();
    estimate.col(k) =
        (graph.WorldFromNode(node) * Eigen::Vector4d(0, 0, 0, 1)).hnormalized();
    truth.col(k) = TrueWorldFromCam(k, scenario.num_keyframes).translation();
  }
  const Sim3d alignment = EstimateSimilarity(estimate, truth, true, "ate");
  double sum = 0.0;
  for (int k = 0; k < scenario.num_keyframes; ++k) {
    sum += (alignment * Eigen::Vector3d(estimate.col(k)) - truth.col(k))
               .squaredNorm();
  }
  return std::sqrt(sum / scenario.num_keyframes);
}

// The loop-closure submap [query = last keyframe, retrieved = keyframe 0]
// with a noise-free prediction, linked to the last node and node 0.
SubmapUpdate CloseLoop(const Scenario& scenario,
                       const std::vector<SubmapPrediction>& chain,
                       SubmapGraph* graph) {
  const int query_keyframe = scenario.num_keyframes - 1;
  const SubmapPrediction loop = Predict(
      scenario, static_cast<int>(chain.size()), {query_keyframe, 0}, true, 0.0);
  const SubmapPrediction& last = chain.back();
  const LoopLink query{graph->NodeOf(last.submap_index,
                                     static_cast<int>(last.frames.size()) - 1),
                       &last.frames.back()};
  const LoopLink retrieved{graph->NodesOfKeyframe(0).front(),
                           &chain.front().frames.front()};
  return graph->AddLoopClosureSubmap(loop, query, retrieved);
}

// A noise-free loop-closure submap [query, retrieved] (submap
// `submap_index`), linked to the first regular node of each keyframe.
SubmapUpdate CloseLoopBetween(const Scenario& scenario,
                              const std::vector<SubmapPrediction>& chain,
                              int submap_index,
                              int query_keyframe,
                              int retrieved_keyframe,
                              SubmapGraph* graph) {
  const auto link = [&](int keyframe) {
    const int id = graph->NodesOfKeyframe(keyframe).front();
    const GraphNode& node = graph->node(id);
    return LoopLink{id,
                    &chain[static_cast<size_t>(node.submap_index)]
                         .frames[static_cast<size_t>(node.frame_index)]};
  };
  const SubmapUpdate update =
      graph->AddLoopClosureSubmap(Predict(scenario,
                                          submap_index,
                                          {query_keyframe, retrieved_keyframe},
                                          true,
                                          0.0),
                                  link(query_keyframe),
                                  link(retrieved_keyframe));
  EXPECT_TRUE(update.solve.converged) << update.solve.termination;
  return update;
}

std::string Message(const std::function<void()>& run) {
  try {
    run();
  } catch (const InputError& error) {
    return error.what();
  }
  return "(no InputError)";
}

TEST(SubmapGraph, NoiseFreeChainReproducesTheTrajectoryForEveryAlignment) {
  for (AlignmentMethod method : {AlignmentMethod::kCalibScale,
                                 AlignmentMethod::kSim3,
                                 AlignmentMethod::kSl4Points}) {
    Scenario scenario;
    BackendOptions options;
    options.alignment.method = method;
    SubmapGraph graph(options);
    const std::vector<SubmapPrediction> chain = PredictChain(scenario);
    for (const SubmapPrediction& submap : chain) {
      const SubmapUpdate update = graph.AddSubmap(submap);
      // A chain is a tree whose initial values satisfy every factor.
      EXPECT_FALSE(update.solve.solved) << update.solve.termination;
      EXPECT_LT(update.solve.final_cost, 1e-12);
    }
    const double ate = CentreAte(graph, scenario);
    std::cout << "[noise-free chain] " << AlignmentMethodName(method)
              << ": ATE " << ate << " m\n";
    // calib-scale uses only depth ratios; the point-based alignments fit
    // float depth maps (relative rounding 6e-8), which bounds their ATE.
    EXPECT_LT(ate, method == AlignmentMethod::kCalibScale ? 1e-9 : 1e-6)
        << AlignmentMethodName(method);
    EXPECT_LT(graph.TotalCost(), 1e-12);
  }
}

TEST(SubmapGraph, BuildsNodesAndEdgesAsMethodMdSays) {
  Scenario scenario;
  const std::vector<SubmapPrediction> chain = PredictChain(scenario);
  SubmapGraph graph;
  int frames = 0;
  for (const SubmapPrediction& submap : chain) {
    const SubmapUpdate update = graph.AddSubmap(submap);
    EXPECT_EQ(update.new_nodes.size(), submap.frames.size());
    frames += static_cast<int>(submap.frames.size());
  }
  // One node per frame occurrence; a chain has one edge less.
  ASSERT_EQ(graph.num_nodes(), frames);
  EXPECT_EQ(graph.num_edges(), frames - 1);
  EXPECT_EQ(graph.num_submaps(), static_cast<int>(chain.size()));
  EXPECT_TRUE(graph.WorldFromNode(0).isIdentity(0.0));
  // Keyframe 3 is submap 0's last frame and submap 1's overlap frame.
  const std::vector<int> copies = graph.NodesOfKeyframe(3);
  ASSERT_EQ(copies.size(), 2u);
  EXPECT_EQ(copies[0], graph.NodeOf(0, 3));
  EXPECT_EQ(copies[1], graph.NodeOf(1, 0));
  EXPECT_TRUE(graph.node(copies[1]).is_overlap_copy);
  EXPECT_FALSE(graph.node(copies[0]).is_overlap_copy);
  int inter = 0;
  for (int e = 0; e < graph.num_edges(); ++e) {
    const GraphEdge& edge = graph.edge(e);
    const GraphNode& from = graph.node(edge.from_node);
    const GraphNode& to = graph.node(edge.to_node);
    if (edge.kind == EdgeKind::kIntra) {
      // E_{i-1} E_i^-1 of consecutive frames of one submap.
      ASSERT_EQ(from.submap_index, to.submap_index);
      ASSERT_EQ(from.frame_index + 1, to.frame_index);
      const SubmapPrediction& submap =
          chain[static_cast<size_t>(to.submap_index)];
      const Eigen::Matrix4d expected =
          (submap.frames[static_cast<size_t>(from.frame_index)].cam_from_world *
           submap.frames[static_cast<size_t>(to.frame_index)]
               .cam_from_world.inverse())
              .matrix();
      EXPECT_LT((edge.measurement - expected).norm(), 1e-12);
      continue;
    }
    ASSERT_EQ(edge.kind, EdgeKind::kInter);
    ++inter;
    // The previous submap's last frame -> the new submap's first frame,
    // with [s I 0; 0 1] (same K) and s the ratio of the submap scales.
    EXPECT_EQ(from.keyframe_index, to.keyframe_index);
    EXPECT_EQ(to.frame_index, 0);
    EXPECT_EQ(from.submap_index + 1, to.submap_index);
    const double s =
        scenario.scale(from.submap_index) / scenario.scale(to.submap_index);
    EXPECT_NEAR(edge.alignment.scale, s, 1e-6);
    Eigen::Matrix4d expected = Eigen::Matrix4d::Identity();
    expected.topLeftCorner<3, 3>() *= s;
    EXPECT_LT((edge.measurement - NormalizeSl4(expected, "x")).norm(), 1e-6);
    EXPECT_EQ(edge.alignment.pixels, OverlapPixels::kConfidentInBoth);
  }
  EXPECT_EQ(inter, static_cast<int>(chain.size()) - 1);
}

TEST(SubmapGraph, LoopClosureCutsTheDriftByMoreThanHalf) {
  struct Variant {
    const char* name;
    BackendOptions options;
  };
  std::vector<Variant> variants(4);
  variants[0].name = "analytic, first-order, orthonormal";
  variants[1].name = "autodiff, first-order, orthonormal";
  variants[1].options.jacobians = JacobianMode::kAutoDiff;
  variants[2].name = "analytic, log chart";
  variants[2].options.chart = BetweenChart::kLog;
  variants[3].name = "analytic, legacy basis";
  variants[3].options.basis = Sl4Basis::kLegacy;
  Scenario scenario;
  // ~1.1 degrees per intra edge. (Longer loops with stronger drift gain
  // less: the single loop factor's correction spreads over all 15 DoF of
  // every node, projective ones included.)
  scenario.yaw_drift_rad = 0.02;
  const std::vector<SubmapPrediction> chain = PredictChain(scenario);
  std::vector<Eigen::Matrix4d> reference;
  for (const Variant& variant : variants) {
    SubmapGraph graph(variant.options);
    for (const SubmapPrediction& submap : chain) graph.AddSubmap(submap);
    const double drifted = CentreAte(graph, scenario);
    const int nodes_before = graph.num_nodes();
    const SubmapUpdate update = CloseLoop(scenario, chain, &graph);
    const double closed = CentreAte(graph, scenario);
    std::cout << "[drifting loop] " << variant.name << ": ATE " << drifted
              << " m -> " << closed << " m after the loop closure ("
              << update.solve.iterations << " iterations, cost "
              << update.solve.initial_cost << " -> " << update.solve.final_cost
              << ")\n";
    EXPECT_GT(drifted, 0.05);
    EXPECT_LT(closed, 0.5 * drifted) << variant.name;
    EXPECT_TRUE(update.solve.solved);
    EXPECT_TRUE(update.solve.converged) << update.solve.termination;
    EXPECT_LT(update.solve.final_cost, update.solve.initial_cost);
    // Two LC nodes, their intra edge and two loop edges to the linked nodes.
    ASSERT_EQ(graph.num_nodes(), nodes_before + 2);
    ASSERT_EQ(update.new_edges.size(), 3u);
    const GraphEdge& to_lc = graph.edge(update.new_edges[0]);
    const GraphEdge& intra = graph.edge(update.new_edges[1]);
    const GraphEdge& from_lc = graph.edge(update.new_edges[2]);
    EXPECT_EQ(to_lc.kind, EdgeKind::kLoop);
    EXPECT_EQ(graph.node(to_lc.from_node).keyframe_index,
              scenario.num_keyframes - 1);
    EXPECT_EQ(to_lc.to_node, update.new_nodes[0]);
    EXPECT_EQ(intra.kind, EdgeKind::kIntra);
    EXPECT_EQ(from_lc.kind, EdgeKind::kLoop);
    EXPECT_EQ(from_lc.from_node, update.new_nodes[1]);
    EXPECT_EQ(from_lc.to_node, 0);
    EXPECT_TRUE(graph.node(update.new_nodes[0]).in_loop_closure_submap);
    // Loop-closure nodes are not copies of keyframes for the trajectory.
    EXPECT_EQ(graph.NodesOfKeyframe(0).size(), 1u);
    if (reference.empty()) {
      for (int n = 0; n < graph.num_nodes(); ++n) {
        reference.push_back(graph.WorldFromNode(n));
      }
    } else if (variant.options.jacobians == JacobianMode::kAutoDiff) {
      // Same problem, same solver: autodiff reaches the same optimum.
      for (int n = 0; n < graph.num_nodes(); ++n) {
        EXPECT_LT(
            (graph.WorldFromNode(n) - reference[static_cast<size_t>(n)]).norm(),
            1e-8);
      }
    }
  }
}

TEST(SubmapGraph, LocalLoopSolveEqualsTheWholeGraphSolve) {
  // Two laps; the loop joins keyframe 39 (inside the last submap, so frames
  // 40 and 41 hang off it) to keyframe 18 one lap earlier (so keyframes
  // 0..18 lie outside the cycle).
  Scenario scenario;
  scenario.num_keyframes = 42;
  scenario.yaw_drift_rad = 0.02;
  const std::vector<SubmapPrediction> chain = PredictChain(scenario);
  const int lap = 21;
  const int query_keyframe = 39;
  const SubmapPrediction loop = Predict(scenario,
                                        static_cast<int>(chain.size()),
                                        {query_keyframe, query_keyframe - lap},
                                        true,
                                        0.0);
  std::vector<std::vector<Eigen::Matrix4d>> results;
  std::vector<int> optimized;
  for (bool restrict : {true, false}) {
    BackendOptions options;
    options.solver.restrict_to_cycles = restrict;
    // Tight tolerances so both runs stop at the optimum itself.
    options.solver.relative_function_tolerance = 1e-14;
    options.solver.absolute_function_tolerance = 0.0;
    SubmapGraph graph(options);
    const SubmapPrediction* query_submap = nullptr;
    int query_frame = -1;
    for (const SubmapPrediction& submap : chain) {
      graph.AddSubmap(submap);
      for (size_t f = 0; f < submap.frames.size(); ++f) {
        if (submap.frames[f].keyframe_index == query_keyframe) {
          query_submap = &submap;
          query_frame = static_cast<int>(f);
        }
      }
    }
    ASSERT_NE(query_submap, nullptr);
    ASSERT_LT(query_frame, static_cast<int>(query_submap->frames.size()) - 1);
    const int retrieved_node = graph.NodesOfKeyframe(query_keyframe - lap)[0];
    const GraphNode& retrieved = graph.node(retrieved_node);
    const SubmapUpdate update = graph.AddLoopClosureSubmap(
        loop,
        {graph.NodeOf(query_submap->submap_index, query_frame),
         &query_submap->frames[static_cast<size_t>(query_frame)]},
        {retrieved_node,
         &chain[static_cast<size_t>(retrieved.submap_index)]
              .frames[static_cast<size_t>(retrieved.frame_index)]});
    EXPECT_TRUE(update.solve.converged) << update.solve.termination;
    optimized.push_back(update.solve.num_nodes_optimized);
    results.emplace_back();
    for (int n = 0; n < graph.num_nodes(); ++n) {
      results.back().push_back(graph.WorldFromNode(n));
    }
  }
  // The local solve touched the cycle only: keyframes 18..39 (22), the
  // second copies of overlap keyframes 19, 23, ..., 39 (6) and the 2 LC
  // nodes; yet every node agrees with the whole-graph solve.
  EXPECT_EQ(optimized[0], 30);
  EXPECT_EQ(optimized[1], static_cast<int>(results[1].size()));
  double worst = 0.0;
  for (size_t n = 0; n < results[0].size(); ++n) {
    worst = std::max(worst, (results[0][n] - results[1][n]).norm());
  }
  std::cout << "[local vs whole-graph solve] " << optimized[0] << " of "
            << optimized[1] << " nodes optimised; max |H_local - H_whole| "
            << worst << "\n";
  EXPECT_LT(worst, 1e-6);
}

TEST(SubmapGraph, SmallCycleFirstThenTheComponentReachesTheWholeGraphOptimum) {
  // Loop A (keyframe 40 -> 1) makes almost the whole chain one cycle; loop B
  // (41 -> 37) then closes a short cycle inside that large component, which
  // is solved first on its own, then the component from there.
  Scenario scenario;
  scenario.num_keyframes = 42;
  scenario.yaw_drift_rad = 0.02;
  const std::vector<SubmapPrediction> chain = PredictChain(scenario);
  std::vector<std::vector<Eigen::Matrix4d>> results;
  std::string last_termination;
  for (bool restrict : {true, false}) {
    BackendOptions options;
    options.solver.restrict_to_cycles = restrict;
    options.solver.relative_function_tolerance = 1e-14;
    options.solver.absolute_function_tolerance = 0.0;
    SubmapGraph graph(options);
    for (const SubmapPrediction& submap : chain) graph.AddSubmap(submap);
    int next_submap = static_cast<int>(chain.size());
    const auto close = [&](int query_keyframe, int retrieved_keyframe) {
      return CloseLoopBetween(scenario,
                              chain,
                              next_submap++,
                              query_keyframe,
                              retrieved_keyframe,
                              &graph);
    };
    close(40, 1);
    const SubmapUpdate second = close(41, 37);
    if (restrict) last_termination = second.solve.termination;
    results.emplace_back();
    for (int n = 0; n < graph.num_nodes(); ++n) {
      results.back().push_back(graph.WorldFromNode(n));
    }
  }
  EXPECT_NE(last_termination.find("new cycle"), std::string::npos)
      << last_termination;
  double worst = 0.0;
  for (size_t n = 0; n < results[0].size(); ++n) {
    worst = std::max(worst, (results[0][n] - results[1][n]).norm());
  }
  std::cout << "[cycle first vs whole-graph solve] max |H_local - H_whole| "
            << worst << "\n";
  EXPECT_LT(worst, 1e-6);
}

// Nodes of a graph of 3.5 laps (keyframe k sees the place of k mod 21) with
// loops from laps 2, 3 and 4 to the first, each closing a cycle through the
// start (the benchmark's worst case, small), solved with `options`.
std::vector<Eigen::Matrix4d> SolveLoopsToTheStart(const BackendOptions& options,
                                                  std::string* termination,
                                                  double* total_cost = nullptr,
                                                  double yaw_drift_rad = 0.02) {
  Scenario scenario;
  scenario.num_keyframes = 74;
  scenario.yaw_drift_rad = yaw_drift_rad;
  const std::vector<SubmapPrediction> chain = PredictChain(scenario);
  SubmapGraph graph(options);
  for (const SubmapPrediction& submap : chain) graph.AddSubmap(submap);
  int next_submap = static_cast<int>(chain.size());
  for (int query_keyframe : {30, 50, 73}) {
    *termination = CloseLoopBetween(scenario,
                                    chain,
                                    next_submap++,
                                    query_keyframe,
                                    query_keyframe % 21,
                                    &graph)
                       .solve.termination;
  }
  if (total_cost != nullptr) *total_cost = graph.TotalCost();
  std::vector<Eigen::Matrix4d> world_from_node;
  for (int n = 0; n < graph.num_nodes(); ++n) {
    world_from_node.push_back(graph.WorldFromNode(n));
  }
  return world_from_node;
}

double WorstDifference(const std::vector<Eigen::Matrix4d>& a,
                       const std::vector<Eigen::Matrix4d>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0.0;
  for (size_t n = 0; n < a.size() && n < b.size(); ++n) {
    worst = std::max(worst, (a[n] - b[n]).cwiseAbs().maxCoeff());
  }
  return worst;
}

// The default engine and solve (block-sparse, cycles only, a small new cycle
// first) against Ceres on the whole graph after every loop, both stopped by
// the step length only, so that both end at the optimum itself (cost
// decreases vanish in round-off before the steps do).
double WorstDifferenceToCeresOptimum(BackendOptions ours,
                                     double yaw_drift_rad) {
  BackendOptions reference = ours;
  reference.solver.engine = SolverEngine::kCeres;
  reference.solver.restrict_to_cycles = false;
  for (BackendOptions* options : {&ours, &reference}) {
    options->solver.relative_function_tolerance = 0.0;
    options->solver.absolute_function_tolerance = 0.0;
    options->solver.parameter_tolerance = 1e-14;
  }
  std::string termination;
  const std::vector<Eigen::Matrix4d> ours_result =
      SolveLoopsToTheStart(ours, &termination, nullptr, yaw_drift_rad);
  return WorstDifference(
      ours_result,
      SolveLoopsToTheStart(reference, &termination, nullptr, yaw_drift_rad));
}

TEST(SubmapGraph, BlockSparseEngineReachesCeresWholeGraphOptimum) {
  const double worst = WorstDifferenceToCeresOptimum(BackendOptions(), 0.02);
  std::cout << "[block-sparse vs Ceres whole graph] max |H_ours - H_ceres| "
            << worst << "\n";
  EXPECT_LT(worst, 1e-8);
}

TEST(SubmapGraph, BlockSparseEngineRecoversFromRejectedSteps) {
  // 2.5 times the drift and next to no damping at the start: the first
  // Gauss-Newton steps overshoot and are rejected. Legacy basis.
  BackendOptions options;
  options.basis = Sl4Basis::kLegacy;
  options.solver.initial_lambda = 1e-12;
  const double worst = WorstDifferenceToCeresOptimum(options, 0.05);
  std::cout << "[block-sparse vs Ceres, rejected steps] max |dH| " << worst
            << "\n";
  EXPECT_LT(worst, 1e-8);
}

TEST(SubmapGraph, EnginesAgreeAtTheDefaultTolerances) {
  // GTSAM's stopping rules end near the optimum, not on it (Ceres' own local
  // and whole-graph solves then differ by a few 1e-3 here): the costs agree
  // to the relative tolerance.
  BackendOptions ceres;
  ceres.solver.engine = SolverEngine::kCeres;
  std::string ours_termination;
  std::string ceres_termination;
  double ours_cost = 0.0;
  double ceres_cost = 0.0;
  SolveLoopsToTheStart(BackendOptions(), &ours_termination, &ours_cost);
  SolveLoopsToTheStart(ceres, &ceres_termination, &ceres_cost);
  EXPECT_NE(ours_termination.find("CONVERGENCE"), std::string::npos)
      << ours_termination;
  EXPECT_NE(ours_termination.find("new cycle"), std::string::npos)
      << ours_termination;
  EXPECT_NEAR(ours_cost, ceres_cost, 1e-5 * ceres_cost);
}

TEST(SubmapGraph, OptimizeKeepsAConvergedGraph) {
  Scenario scenario;
  scenario.yaw_drift_rad = 0.02;
  const std::vector<SubmapPrediction> chain = PredictChain(scenario);
  SubmapGraph graph;
  for (const SubmapPrediction& submap : chain) graph.AddSubmap(submap);
  CloseLoop(scenario, chain, &graph);
  const double cost = graph.TotalCost();
  const SolveSummary again = graph.Optimize();
  EXPECT_TRUE(again.solved);
  EXPECT_NEAR(again.initial_cost, cost, 1e-9 * (1.0 + cost));
  EXPECT_LE(again.final_cost, again.initial_cost);
  EXPECT_LT(again.iterations, 5);
}

TEST(SubmapGraph, RejectsSingularOrNonFiniteIntrinsicsNamingSubmapAndFrame) {
  Scenario scenario;
  std::vector<SubmapPrediction> chain = PredictChain(scenario);
  for (double bad : {0.0, std::numeric_limits<double>::quiet_NaN()}) {
    SubmapGraph graph;
    graph.AddSubmap(chain[0]);
    SubmapPrediction broken = chain[1];
    broken.frames[2].intrinsics(0, 0) = bad;
    broken.frames[2].intrinsics(1, 1) = bad;
    const std::string message = Message([&] { graph.AddSubmap(broken); });
    EXPECT_NE(message.find("submap 1, frame 2 (keyframe 5): intrinsic matrix"),
              std::string::npos)
        << message;
    // Nothing was added.
    EXPECT_EQ(graph.num_nodes(), static_cast<int>(chain[0].frames.size()));
  }
}

TEST(SubmapGraph, RejectsNonRigidPosesAndMismatchedOverlap) {
  Scenario scenario;
  std::vector<SubmapPrediction> chain = PredictChain(scenario);
  SubmapGraph graph;
  graph.AddSubmap(chain[0]);
  SubmapPrediction sheared = chain[1];
  sheared.frames[1].cam_from_world.matrix()(0, 1) += 0.3;
  EXPECT_NE(Message([&] { graph.AddSubmap(sheared); })
                .find("submap 1, frame 1 (keyframe 4): cam_from_world is not "
                      "a finite rigid transform"),
            std::string::npos);
  SubmapPrediction wrong_overlap = chain[1];
  wrong_overlap.frames[0].keyframe_index = 9;
  EXPECT_NE(Message([&] {
              graph.AddSubmap(wrong_overlap);
            }).find("must be the overlap frame, keyframe 3"),
            std::string::npos);
  SubmapPrediction lonely = chain[1];
  lonely.frames.resize(1);
  EXPECT_NE(Message([&] { graph.AddSubmap(lonely); }).find("has 1 frames"),
            std::string::npos);
  EXPECT_NE(Message([&] { graph.AddSubmap(chain[0]); }).find("already added"),
            std::string::npos);
}

TEST(SubmapGraph, UnconfidentOverlapFallsBackThenFailsNamingBothCopies) {
  Scenario scenario;
  std::vector<SubmapPrediction> chain = PredictChain(scenario);
  SubmapPrediction unconfident = chain[1];
  unconfident.frames[0].confidence.setZero();
  {
    // Only the new copy is unconfident: the previous copy's pixels decide.
    SubmapGraph graph;
    graph.AddSubmap(chain[0]);
    const SubmapUpdate update = graph.AddSubmap(unconfident);
    const GraphEdge& inter = graph.edge(update.new_edges.front());
    ASSERT_EQ(inter.kind, EdgeKind::kInter);
    EXPECT_EQ(inter.alignment.pixels, OverlapPixels::kConfidentInPrevious);
    EXPECT_NE(inter.alignment.note.find("confident in the previous copy"),
              std::string::npos);
    EXPECT_NEAR(
        inter.alignment.scale, scenario.scale(0) / scenario.scale(1), 1e-6);
  }
  // Both copies without confidence: no fallback is left.
  chain[0].frames.back().confidence.setZero();
  SubmapGraph graph;
  graph.AddSubmap(chain[0]);
  const std::string message = Message([&] { graph.AddSubmap(unconfident); });
  EXPECT_NE(message.find("too few confident overlap pixels"), std::string::npos)
      << message;
  EXPECT_NE(message.find("submap 0, frame 3 (keyframe 3)"), std::string::npos)
      << message;
  EXPECT_NE(message.find("submap 1, frame 0 (keyframe 3)"), std::string::npos)
      << message;
}

TEST(SubmapGraph, RejectsBadLoopClosureSubmaps) {
  Scenario scenario;
  const std::vector<SubmapPrediction> chain = PredictChain(scenario);
  SubmapGraph graph;
  for (const SubmapPrediction& submap : chain) graph.AddSubmap(submap);
  SubmapPrediction loop =
      Predict(scenario, 99, {scenario.num_keyframes - 1, 0}, true, 0.0);
  const LoopLink query{graph.num_nodes() - 1, &chain.back().frames.back()};
  const LoopLink retrieved{0, &chain.front().frames.front()};
  EXPECT_NE(
      Message([&] { graph.AddSubmap(loop); }).find("is a loop-closure submap"),
      std::string::npos);
  SubmapPrediction three = loop;
  three.frames.push_back(loop.frames[0]);
  EXPECT_NE(Message([&] {
              graph.AddLoopClosureSubmap(three, query, retrieved);
            }).find("has 3 frames; expected 2"),
            std::string::npos);
  EXPECT_NE(
      Message([&] {
        graph.AddLoopClosureSubmap(loop, LoopLink{12345, nullptr}, retrieved);
      }).find("query node 12345 is not a node"),
      std::string::npos);
  // The retrieved link must be the keyframe of LC frame 1.
  const LoopLink wrong{1, &chain.front().frames[1]};
  EXPECT_NE(Message([&] {
              graph.AddLoopClosureSubmap(loop, query, wrong);
            }).find("retrieved node 1 is keyframe 1"),
            std::string::npos);
}

TEST(BackendOptions, CheckRejectsInvalidSettings) {
  BackendOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why));
  options.sigma = 0.0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("sigma"), std::string::npos);
  EXPECT_THROW(SubmapGraph graph(options), InputError);
  options = BackendOptions();
  options.jacobians = JacobianMode::kAutoDiff;
  options.chart = BetweenChart::kLog;
  EXPECT_FALSE(options.Check(&why));
  options = BackendOptions();
  options.solver.max_iterations = 0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("max_iterations"), std::string::npos);
}

}  // namespace
}  // namespace vggt_slam
