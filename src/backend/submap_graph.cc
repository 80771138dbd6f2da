#include "vggt_slam/backend/submap_graph.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/iteration_callback.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <sstream>
#include <unordered_map>

#include "block_cholesky.h"
#include "sl4_factor.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {
namespace {

// GTSAM's absoluteErrorTol: Ceres only has the relative test built in.
class AbsoluteDecreaseCallback final : public ceres::IterationCallback {
 public:
  explicit AbsoluteDecreaseCallback(double tolerance) : tolerance_(tolerance) {}
  ceres::CallbackReturnType operator()(
      const ceres::IterationSummary& summary) override {
    if (summary.iteration > 0 && summary.step_is_successful &&
        summary.cost_change < tolerance_) {
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    return ceres::SOLVER_CONTINUE;
  }

 private:
  double tolerance_;
};

std::string FrameContext(int submap_index,
                         int frame_index,
                         const FramePrediction& frame) {
  std::ostringstream stream;
  stream << "submap " << submap_index << ", frame " << frame_index;
  if (frame.keyframe_index >= 0) {
    stream << " (keyframe " << frame.keyframe_index << ")";
  }
  return stream.str();
}

void CheckFrame(int submap_index,
                int frame_index,
                const FramePrediction& frame) {
  const std::string context = FrameContext(submap_index, frame_index, frame);
  CheckIntrinsics(frame.intrinsics, context);
  const Eigen::Matrix4d cam_from_world = frame.cam_from_world.matrix();
  const Eigen::Matrix3d rotation = cam_from_world.topLeftCorner<3, 3>();
  if (!cam_from_world.allFinite() ||
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm() >
          1e-6 ||
      rotation.determinant() <= 0.0 ||
      !cam_from_world.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1))) {
    VGGT_SLAM_THROW_INPUT(context << ": cam_from_world is not a finite rigid "
                                     "transform (rotation must be orthonormal "
                                     "with det +1)");
  }
  if (frame.depth.rows() != frame.confidence.rows() ||
      frame.depth.cols() != frame.confidence.cols()) {
    VGGT_SLAM_THROW_INPUT(
        context << ": depth " << frame.depth.cols() << "x" << frame.depth.rows()
                << " and confidence " << frame.confidence.cols() << "x"
                << frame.confidence.rows() << " must have the same size");
  }
}

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

}  // namespace

const char* JacobianModeName(JacobianMode mode) {
  return mode == JacobianMode::kAutoDiff ? "autodiff" : "analytic";
}

const char* BetweenChartName(BetweenChart chart) {
  switch (chart) {
    case BetweenChart::kFirstOrder:
      return "first-order";
    case BetweenChart::kLog:
      return "log";
  }
  return "unknown";
}

const char* SolverEngineName(SolverEngine engine) {
  switch (engine) {
    case SolverEngine::kBlockSparse:
      return "block-sparse";
    case SolverEngine::kCeres:
      return "ceres";
  }
  return "unknown";
}

const char* EdgeKindName(EdgeKind kind) {
  switch (kind) {
    case EdgeKind::kIntra:
      return "intra";
    case EdgeKind::kInter:
      return "inter";
    case EdgeKind::kLoop:
      return "loop";
  }
  return "unknown";
}

bool SolverOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(max_iterations >= 1, max_iterations, ">= 1");
  VGGT_SLAM_CHECK_OPTION(
      relative_function_tolerance >= 0.0, relative_function_tolerance, ">= 0");
  VGGT_SLAM_CHECK_OPTION(
      absolute_function_tolerance >= 0.0, absolute_function_tolerance, ">= 0");
  VGGT_SLAM_CHECK_OPTION(
      parameter_tolerance >= 0.0, parameter_tolerance, ">= 0");
  VGGT_SLAM_CHECK_OPTION(initial_lambda > 0.0, initial_lambda, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      skip_cost_tolerance >= 0.0, skip_cost_tolerance, ">= 0");
  VGGT_SLAM_CHECK_OPTION(num_threads >= 1, num_threads, ">= 1");
  return true;
}

bool BackendOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_NESTED_OPTIONS(alignment);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(solver);
  VGGT_SLAM_CHECK_OPTION(
      sigma > 0.0 && std::isfinite(sigma), sigma, "a positive finite number");
  VGGT_SLAM_CHECK_OPTION(
      conf_threshold_percent >= 0.0 && conf_threshold_percent <= 100.0,
      conf_threshold_percent,
      "in [0, 100]");
  if (jacobians == JacobianMode::kAutoDiff && chart == BetweenChart::kLog) {
    return Fail(why,
                std::string("chart must be first-order with automatic "
                            "differentiation (got ") +
                    BetweenChartName(chart) +
                    "; the matrix logarithm has no Jet version)");
  }
  return true;
}

struct SubmapGraph::Impl {
  explicit Impl(const BackendOptions& graph_options)
      : options(graph_options), manifold(graph_options.basis) {}

  // The overlap copy that the next regular submap connects to.
  struct PreviousFrame {
    FramePrediction frame;
    int node_id = -1;
  };
  struct Neighbour {
    int edge = -1;
    int node = -1;
  };
  // The factors of one block-sparse solve, linearised at the current values:
  // whitened residual and Jacobians with respect to the tangents of the
  // variable endpoints (15x15 each).
  struct LinearFactor {
    int edge = -1;
    int var_a = -1;  // variable index of edge.from_node, -1 when held
    int var_b = -1;
    int pair = -1;  // BlockCholesky pair of (var_a, var_b), -1 if none
    Vector15d residual;
    BlockCholesky::Block jacobian_a;
    BlockCholesky::Block jacobian_b;
  };

  BackendOptions options;
  Sl4Manifold manifold;                 // shared by all nodes
  std::deque<Matrix4dRowMajor> values;  // deque: stable block addresses
  std::vector<GraphNode> nodes;
  std::vector<GraphEdge> edges;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;  // per edge
  std::vector<std::vector<Neighbour>> adjacency;            // per node
  std::map<int, std::vector<int>> submap_nodes;
  std::unordered_map<int, std::vector<int>> keyframe_nodes;
  std::unique_ptr<PreviousFrame> previous;
  int num_submaps = 0;
  // Scratch of RunBlockSparse, kept from solve to solve: allocating its
  // ~15 MB afresh cost a tenth of a loop solve in page faults.
  std::vector<LinearFactor> linear_factors;
  BlockCholesky cholesky;

  int ResolveSubmapIndex(const SubmapPrediction& submap) const {
    const int index =
        submap.submap_index >= 0 ? submap.submap_index : num_submaps;
    if (submap_nodes.count(index) != 0) {
      VGGT_SLAM_THROW_INPUT("submap " << index
                                      << " was already added; submap indices "
                                         "must be unique");
    }
    return index;
  }

  int AddNode(int submap_index,
              int frame_index,
              const FramePrediction& frame,
              bool in_loop_closure_submap,
              float confidence_threshold,
              const Eigen::Matrix4d& world_from_node) {
    GraphNode node;
    node.id = static_cast<int>(nodes.size());
    node.submap_index = submap_index;
    node.frame_index = frame_index;
    node.keyframe_index = frame.keyframe_index;
    node.in_loop_closure_submap = in_loop_closure_submap;
    node.is_overlap_copy =
        !in_loop_closure_submap && frame_index == 0 && !nodes.empty();
    node.timestamp_s = frame.timestamp_s;
    node.image_name = frame.image_name;
    node.intrinsics = frame.intrinsics;
    node.confidence_threshold = confidence_threshold;
    values.push_back(world_from_node);
    adjacency.emplace_back();
    submap_nodes[submap_index].push_back(node.id);
    if (!in_loop_closure_submap && frame.keyframe_index >= 0) {
      keyframe_nodes[frame.keyframe_index].push_back(node.id);
    }
    nodes.push_back(std::move(node));
    return nodes.back().id;
  }

  double EdgeCost(int edge_id) const {
    const GraphEdge& edge = edges[static_cast<size_t>(edge_id)];
    const double* parameters[2] = {
        values[static_cast<size_t>(edge.from_node)].data(),
        values[static_cast<size_t>(edge.to_node)].data()};
    Vector15d residual;
    if (!costs[static_cast<size_t>(edge_id)]->Evaluate(
            parameters, residual.data(), nullptr)) {
      return std::numeric_limits<double>::infinity();
    }
    return 0.5 * residual.squaredNorm();
  }

  // Adds the factor and returns its cost at the current values.
  double AddEdge(int from,
                 int to,
                 EdgeKind kind,
                 const Eigen::Matrix4d& measurement,
                 const OverlapAlignment& alignment,
                 SubmapUpdate* update) {
    GraphEdge edge;
    edge.id = static_cast<int>(edges.size());
    edge.from_node = from;
    edge.to_node = to;
    edge.kind = kind;
    edge.measurement = measurement;
    edge.alignment = alignment;
    if (options.jacobians == JacobianMode::kAutoDiff) {
      costs.push_back(
          std::make_unique<
              ceres::AutoDiffCostFunction<Sl4BetweenFunctor, 15, 16, 16>>(
              new Sl4BetweenFunctor(
                  measurement, options.sigma, options.basis)));
    } else {
      costs.push_back(std::make_unique<Sl4BetweenCost>(
          measurement, options.sigma, options.basis, options.chart));
    }
    adjacency[static_cast<size_t>(from)].push_back({edge.id, to});
    adjacency[static_cast<size_t>(to)].push_back({edge.id, from});
    update->new_edges.push_back(edge.id);
    edges.push_back(std::move(edge));
    const double cost = EdgeCost(edges.back().id);
    VGGT_SLAM_CHECK(std::isfinite(cost),
                    "between factor of edge "
                        << edges.back().id << " failed at its initial value");
    return cost;
  }

  Eigen::Matrix4d Value(int node_id) const {
    return values[static_cast<size_t>(node_id)];
  }

  AlignmentOptions EdgeAlignmentOptions() const {
    AlignmentOptions alignment = options.alignment;
    // A distinct, reproducible RANSAC stream per edge.
    alignment.seed = options.alignment.seed + edges.size();
    return alignment;
  }

  // Edges on no cycle (Tarjan's bridge search, iterative).
  std::vector<char> FindBridges() const {
    const size_t n = nodes.size();
    std::vector<int> discovery(n, -1);
    std::vector<int> low(n, 0);
    std::vector<char> bridge(edges.size(), 0);
    struct Frame {
      int node;
      int parent_edge;
      size_t next;
    };
    std::vector<Frame> stack;
    int time = 0;
    for (size_t start = 0; start < n; ++start) {
      if (discovery[start] >= 0) continue;
      discovery[start] = low[start] = time++;
      stack.push_back({static_cast<int>(start), -1, 0});
      while (!stack.empty()) {
        Frame& frame = stack.back();
        const std::vector<Neighbour>& around =
            adjacency[static_cast<size_t>(frame.node)];
        if (frame.next < around.size()) {
          const Neighbour next = around[frame.next++];
          if (next.edge == frame.parent_edge) continue;
          const size_t other = static_cast<size_t>(next.node);
          if (discovery[other] < 0) {
            discovery[other] = low[other] = time++;
            stack.push_back({next.node, next.edge, 0});
          } else {
            low[static_cast<size_t>(frame.node)] = std::min(
                low[static_cast<size_t>(frame.node)], discovery[other]);
          }
          continue;
        }
        const Frame done = frame;
        stack.pop_back();
        if (stack.empty()) break;
        const size_t parent = static_cast<size_t>(stack.back().node);
        const size_t child = static_cast<size_t>(done.node);
        low[parent] = std::min(low[parent], low[child]);
        if (low[child] > discovery[parent]) {
          bridge[static_cast<size_t>(done.parent_edge)] = 1;
        }
      }
    }
    return bridge;
  }

  // Levenberg-Marquardt over `component` (node ids: every node the factors
  // touch) and the given factors, with the nodes `held` constant; other nodes
  // are not touched.
  SolveSummary RunSolver(const std::vector<int>& component,
                         const std::vector<int>& factor_ids,
                         const std::vector<int>& held) {
    if (factor_ids.empty()) {
      SolveSummary result;
      result.num_nodes_optimized = static_cast<int>(component.size());
      result.converged = true;
      result.termination = "skipped: no factors";
      return result;
    }
    Timer timer;
    SolveSummary result = options.solver.engine == SolverEngine::kCeres
                              ? RunCeres(component, factor_ids, held)
                              : RunBlockSparse(component, factor_ids, held);
    result.num_nodes_optimized = static_cast<int>(component.size());
    result.time_s = timer.ElapsedSeconds();
    return result;
  }

  SolveSummary RunCeres(const std::vector<int>& component,
                        const std::vector<int>& factor_ids,
                        const std::vector<int>& held) {
    SolveSummary result;
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    for (int node : component) {
      problem.AddParameterBlock(
          values[static_cast<size_t>(node)].data(), 16, &manifold);
    }
    for (int node : held) {
      problem.SetParameterBlockConstant(
          values[static_cast<size_t>(node)].data());
    }
    for (int id : factor_ids) {
      const GraphEdge& edge = edges[static_cast<size_t>(id)];
      problem.AddResidualBlock(
          costs[static_cast<size_t>(id)].get(),
          nullptr,
          values[static_cast<size_t>(edge.from_node)].data(),
          values[static_cast<size_t>(edge.to_node)].data());
    }
    ceres::Solver::Options solver_options;
    solver_options.minimizer_type = ceres::TRUST_REGION;
    solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    solver_options.sparse_linear_algebra_library_type =
        ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)
            ? ceres::SUITE_SPARSE
            : ceres::EIGEN_SPARSE;
    solver_options.max_num_iterations = options.solver.max_iterations;
    solver_options.function_tolerance =
        options.solver.relative_function_tolerance;
    solver_options.parameter_tolerance = options.solver.parameter_tolerance;
    solver_options.initial_trust_region_radius =
        1.0 / options.solver.initial_lambda;
    solver_options.num_threads = options.solver.num_threads;
    solver_options.logging_type = ceres::SILENT;
    AbsoluteDecreaseCallback absolute_decrease(
        options.solver.absolute_function_tolerance);
    solver_options.callbacks.push_back(&absolute_decrease);
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    result.solved = true;
    result.converged = summary.termination_type == ceres::CONVERGENCE ||
                       summary.termination_type == ceres::USER_SUCCESS;
    result.iterations =
        summary.num_successful_steps + summary.num_unsuccessful_steps;
    result.initial_cost = summary.initial_cost;
    result.final_cost = summary.final_cost;
    result.termination =
        std::string(ceres::TerminationTypeToString(summary.termination_type)) +
        ": " + summary.message;
    return result;
  }

  // 1/2 sum of squared residuals at the current values (infinite when a
  // factor fails), leaving each factor's residual in `factors`; with
  // `linearise`, also its tangent Jacobians.
  double EvaluateFactors(std::vector<LinearFactor>* factors,
                         bool linearise) const {
    using AmbientJacobian = Eigen::Matrix<double, 15, 16, Eigen::RowMajor>;
    using TangentJacobian = Eigen::Matrix<double, 15, 15, Eigen::RowMajor>;
    double cost = 0.0;
    for (LinearFactor& factor : *factors) {
      const GraphEdge& edge = edges[static_cast<size_t>(factor.edge)];
      const double* parameters[2] = {
          values[static_cast<size_t>(edge.from_node)].data(),
          values[static_cast<size_t>(edge.to_node)].data()};
      AmbientJacobian ambient[2];
      double* jacobians[2] = {
          linearise && factor.var_a >= 0 ? ambient[0].data() : nullptr,
          linearise && factor.var_b >= 0 ? ambient[1].data() : nullptr};
      // A factor that cannot be evaluated (no principal logarithm) makes
      // the point unusable, as a false return does in Ceres.
      if (!costs[static_cast<size_t>(factor.edge)]->Evaluate(
              parameters,
              factor.residual.data(),
              linearise ? jacobians : nullptr)) {
        return std::numeric_limits<double>::infinity();
      }
      cost += 0.5 * factor.residual.squaredNorm();
      BlockCholesky::Block* tangent[2] = {&factor.jacobian_a,
                                          &factor.jacobian_b};
      for (int k = 0; k < 2; ++k) {
        if (jacobians[k] == nullptr) continue;
        TangentJacobian product;
        manifold.RightMultiplyByPlusJacobian(
            parameters[k], 15, ambient[k].data(), product.data());
        *tangent[k] = product;
      }
    }
    return cost;
  }

  // Levenberg-Marquardt with the trust-region rules of Ceres' (radius
  // 1/lambda, damping diag(J^T J) / radius clamped as Ceres does, step
  // acceptance at a relative decrease of 1e-3, Nielsen's radius update) and
  // GTSAM's stopping tests, on the block normal equations. What Ceres spends
  // per iteration on the scalar J^T J product, its CHOLMOD factorisation
  // and the manifold products is here a few dense 15x15 products per factor
  // and BlockCholesky.
  SolveSummary RunBlockSparse(const std::vector<int>& component,
                              const std::vector<int>& factor_ids,
                              const std::vector<int>& held) {
    constexpr int kB = BlockCholesky::kBlockSize;
    // Ceres' defaults for what GTSAM has no counterpart of.
    constexpr double kMinRelativeDecrease = 1e-3;
    constexpr double kMinDiagonal = 1e-6;
    constexpr double kMaxDiagonal = 1e32;
    constexpr double kMaxRadius = 1e16;
    constexpr double kMinRadius = 1e-32;
    constexpr double kGradientTolerance = 1e-10;
    std::unordered_map<int, int> var_of_node;
    std::vector<char> is_held(nodes.size(), 0);
    for (int node : held) is_held[static_cast<size_t>(node)] = 1;
    std::vector<int> variables;
    for (int node : component) {
      if (is_held[static_cast<size_t>(node)]) continue;
      var_of_node[node] = static_cast<int>(variables.size());
      variables.push_back(node);
    }
    const auto var_of = [&](int node) {
      const auto found = var_of_node.find(node);
      return found == var_of_node.end() ? -1 : found->second;
    };
    std::vector<LinearFactor>& factors = linear_factors;
    factors.resize(factor_ids.size());
    std::vector<std::pair<int, int>> pairs;
    for (size_t f = 0; f < factor_ids.size(); ++f) {
      LinearFactor& factor = factors[f];
      const GraphEdge& edge = edges[static_cast<size_t>(factor_ids[f])];
      factor.edge = factor_ids[f];
      factor.var_a = var_of(edge.from_node);
      factor.var_b = var_of(edge.to_node);
      factor.pair = -1;
      if (factor.var_a >= 0 && factor.var_b >= 0) {
        factor.pair = static_cast<int>(pairs.size());
        pairs.emplace_back(factor.var_a, factor.var_b);
      }
    }
    const int num_unknowns = kB * static_cast<int>(variables.size());
    cholesky.Analyze(static_cast<int>(variables.size()), pairs);
    Eigen::VectorXd gradient(num_unknowns);
    const auto assemble = [&] {
      cholesky.SetZero();
      gradient.setZero();
      for (const LinearFactor& factor : factors) {
        const int vars[2] = {factor.var_a, factor.var_b};
        const BlockCholesky::Block* jacobians[2] = {&factor.jacobian_a,
                                                    &factor.jacobian_b};
        for (int k = 0; k < 2; ++k) {
          if (vars[k] < 0) continue;
          // lazyProduct: at 15x15 Eigen's blocked GEMM (packing) costs
          // more than the arithmetic. BlockCholesky reads only the lower
          // triangle of a diagonal block.
          cholesky.Diagonal(vars[k]).triangularView<Eigen::Lower>() +=
              jacobians[k]->transpose().lazyProduct(*jacobians[k]);
          gradient.segment<kB>(kB * vars[k]).noalias() +=
              jacobians[k]->transpose() * factor.residual;
        }
        if (factor.pair >= 0) {
          cholesky.OffDiagonal(factor.pair) +=
              factor.jacobian_a.transpose().lazyProduct(factor.jacobian_b);
        }
      }
    };
    SolveSummary result;
    result.solved = true;
    double cost = EvaluateFactors(&factors, true);
    result.initial_cost = cost;
    result.final_cost = cost;
    if (!std::isfinite(cost)) {
      result.termination = "FAILURE: a factor fails at the initial values";
      return result;
    }
    assemble();
    double radius = 1.0 / options.solver.initial_lambda;
    double decrease_factor = 2.0;
    std::vector<Matrix4dRowMajor> saved(variables.size());
    Eigen::VectorXd damping(num_unknowns);
    Eigen::VectorXd step;
    std::string termination = "NO_CONVERGENCE: maximum iterations reached";
    for (int iteration = 0; iteration < options.solver.max_iterations;
         ++iteration) {
      if (gradient.lpNorm<Eigen::Infinity>() <= kGradientTolerance) {
        result.converged = true;
        termination = "CONVERGENCE: gradient tolerance reached";
        break;
      }
      for (size_t v = 0; v < variables.size(); ++v) {
        damping.segment<kB>(kB * static_cast<int>(v)) =
            cholesky.Diagonal(static_cast<int>(v))
                .diagonal()
                .cwiseMax(kMinDiagonal)
                .cwiseMin(kMaxDiagonal) /
            radius;
      }
      ++result.iterations;
      bool accepted = false;
      if (cholesky.Factorize(damping)) {
        cholesky.Solve(-gradient, &step);
        // The model's decrease, from the linearised residuals.
        double model_cost = 0.0;
        for (const LinearFactor& factor : factors) {
          Vector15d model = factor.residual;
          if (factor.var_a >= 0) {
            model.noalias() +=
                factor.jacobian_a * step.segment<kB>(kB * factor.var_a);
          }
          if (factor.var_b >= 0) {
            model.noalias() +=
                factor.jacobian_b * step.segment<kB>(kB * factor.var_b);
          }
          model_cost += 0.5 * model.squaredNorm();
        }
        const double model_decrease = cost - model_cost;
        double parameter_norm = 0.0;
        for (size_t v = 0; v < variables.size(); ++v) {
          Matrix4dRowMajor& value = values[static_cast<size_t>(variables[v])];
          saved[v] = value;
          parameter_norm += value.squaredNorm();
        }
        const double parameter_tolerance = options.solver.parameter_tolerance;
        if (step.norm() <= parameter_tolerance * (std::sqrt(parameter_norm) +
                                                  parameter_tolerance)) {
          result.converged = true;
          termination = "CONVERGENCE: parameter tolerance reached";
          break;
        }
        for (size_t v = 0; v < variables.size(); ++v) {
          manifold.Plus(saved[v].data(),
                        step.data() + kB * static_cast<int>(v),
                        values[static_cast<size_t>(variables[v])].data());
        }
        const double new_cost = EvaluateFactors(&factors, false);
        const double decrease = cost - new_cost;
        const double rho = decrease / model_decrease;
        if (model_decrease > 0.0 && std::isfinite(new_cost) &&
            rho > kMinRelativeDecrease) {
          accepted = true;
          radius = std::min(
              kMaxRadius,
              radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3)));
          decrease_factor = 2.0;
          const bool relative =
              decrease <= options.solver.relative_function_tolerance * cost;
          const bool absolute =
              decrease < options.solver.absolute_function_tolerance;
          cost = EvaluateFactors(&factors, true);
          assemble();
          if (relative || absolute) {
            result.converged = true;
            termination =
                relative ? "CONVERGENCE: function tolerance reached"
                         : "CONVERGENCE: absolute function tolerance reached";
            break;
          }
        } else {
          for (size_t v = 0; v < variables.size(); ++v) {
            values[static_cast<size_t>(variables[v])] = saved[v];
          }
          // The candidate overwrote the residuals the model needs.
          EvaluateFactors(&factors, false);
        }
      }
      if (!accepted) {
        radius /= decrease_factor;
        decrease_factor *= 2.0;
        if (radius < kMinRadius) {
          termination = "FAILURE: trust region radius below its minimum";
          break;
        }
      }
    }
    result.final_cost = cost;
    result.termination = termination;
    return result;
  }

  SolveSummary SolveAll() {
    std::vector<int> all_nodes(nodes.size());
    std::vector<int> all_edges(edges.size());
    for (size_t i = 0; i < nodes.size(); ++i)
      all_nodes[i] = static_cast<int>(i);
    for (size_t i = 0; i < edges.size(); ++i)
      all_edges[i] = static_cast<int>(i);
    if (nodes.empty()) return SolveSummary();
    return RunSolver(all_nodes, all_edges, {0});
  }

  // Re-solves after `new_edges` were added. Exact but local: the factors are
  // invariant to a common left transform of all nodes, so a bridge (an edge
  // on no cycle) is satisfied at the optimum, and each 2-edge-connected
  // component can be optimised alone with its node nearest to node 0 held;
  // what hangs off its other nodes then moves rigidly with them. New edges
  // that are all bridges (a submap without a loop) change nothing, so a
  // chain costs no solve at all and a loop costs only its cycles.
  SolveSummary SolveAfter(const std::vector<int>& new_edges, double new_cost) {
    // Satisfied new factors leave the gradient, hence the optimum, as it
    // was; this is the common case and needs no graph search.
    if (new_cost <= options.solver.skip_cost_tolerance) {
      SolveSummary skipped;
      skipped.converged = true;
      skipped.initial_cost = new_cost;
      skipped.final_cost = new_cost;
      skipped.termination = "skipped: the new factors are satisfied";
      return skipped;
    }
    if (!options.solver.restrict_to_cycles) return SolveAll();
    const std::vector<char> bridge = FindBridges();
    std::vector<int> seeds;
    for (int id : new_edges) {
      if (!bridge[static_cast<size_t>(id)]) {
        seeds.push_back(edges[static_cast<size_t>(id)].from_node);
      }
    }
    if (seeds.empty()) {
      // Only bridges: unsatisfied ones cannot arise from Add*, which
      // initialises new nodes through them, but solve them exactly anyway.
      return SolveAll();
    }
    // The component: nodes reachable from the seeds without crossing a
    // bridge, and the factors inside it.
    std::vector<char> inside(nodes.size(), 0);
    std::vector<int> component;
    std::vector<int> factors;
    std::vector<int> queue;
    for (int seed : seeds) {
      if (inside[static_cast<size_t>(seed)]) continue;
      inside[static_cast<size_t>(seed)] = 1;
      queue.push_back(seed);
    }
    while (!queue.empty()) {
      const int node = queue.back();
      queue.pop_back();
      component.push_back(node);
      for (const Neighbour& next : adjacency[static_cast<size_t>(node)]) {
        if (bridge[static_cast<size_t>(next.edge)]) continue;
        if (!inside[static_cast<size_t>(next.node)]) {
          inside[static_cast<size_t>(next.node)] = 1;
          queue.push_back(next.node);
        }
      }
    }
    for (size_t id = 0; id < edges.size(); ++id) {
      if (!bridge[id] && inside[static_cast<size_t>(edges[id].from_node)]) {
        factors.push_back(static_cast<int>(id));
      }
    }
    // Held node: the component's node closest to node 0 (breadth first).
    const int fixed = NearestToOrigin(inside);
    std::vector<Eigen::Matrix4d> before;
    before.reserve(component.size());
    for (int node : component) before.push_back(Value(node));
    SolveSummary result =
        SolveComponent(component, factors, fixed, new_edges, bridge);
    // Carry what hangs off each moved node along with it.
    std::vector<char> visited = inside;
    for (size_t i = 0; i < component.size(); ++i) {
      const int anchor = component[i];
      if (anchor == fixed) continue;
      const Eigen::Matrix4d correction = Value(anchor) * before[i].inverse();
      std::vector<int> stack = {anchor};
      while (!stack.empty()) {
        const int node = stack.back();
        stack.pop_back();
        for (const Neighbour& next : adjacency[static_cast<size_t>(node)]) {
          if (visited[static_cast<size_t>(next.node)]) continue;
          visited[static_cast<size_t>(next.node)] = 1;
          Matrix4dRowMajor& value = values[static_cast<size_t>(next.node)];
          value = correction * Eigen::Matrix4d(value);
          stack.push_back(next.node);
        }
      }
    }
    return result;
  }

  // Shortest path from `from` to `to` (node ids, both ends included) over
  // edges that are neither bridges nor in `excluded`; empty when none.
  std::vector<int> ShortestPath(int from,
                                int to,
                                const std::vector<char>& bridge,
                                const std::vector<char>& excluded) const {
    std::vector<int> parent(nodes.size(), -2);
    std::deque<int> frontier = {from};
    parent[static_cast<size_t>(from)] = -1;
    while (!frontier.empty() && parent[static_cast<size_t>(to)] == -2) {
      const int node = frontier.front();
      frontier.pop_front();
      for (const Neighbour& next : adjacency[static_cast<size_t>(node)]) {
        const size_t edge = static_cast<size_t>(next.edge);
        if (bridge[edge] || excluded[edge] ||
            parent[static_cast<size_t>(next.node)] != -2) {
          continue;
        }
        parent[static_cast<size_t>(next.node)] = node;
        frontier.push_back(next.node);
      }
    }
    std::vector<int> path;
    if (parent[static_cast<size_t>(to)] == -2) return path;
    for (int node = to; node >= 0; node = parent[static_cast<size_t>(node)]) {
      path.push_back(node);
    }
    return path;
  }

  // Solves `component` (a 2-edge-connected part with its `factors`, node
  // `fixed` held). When the new edges close one cycle through a small part of
  // it (a loop closure late in a long trajectory), that cycle -- the new
  // nodes and the shortest old path between the two old nodes they attach
  // to -- is solved first with its surroundings held: it carries nearly all
  // of the new error, and Levenberg-Marquardt on it is cheap. The whole
  // component is then solved from there with the usual stopping rules, so
  // the optimum and the convergence test are those of a single solve, which
  // needs several more whole-component iterations from the raw initial guess.
  SolveSummary SolveComponent(const std::vector<int>& component,
                              const std::vector<int>& factors,
                              int fixed,
                              const std::vector<int>& new_edges,
                              const std::vector<char>& bridge) {
    std::vector<char> is_new_edge(edges.size(), 0);
    for (int id : new_edges) is_new_edge[static_cast<size_t>(id)] = 1;
    // New nodes have only new edges; the old nodes that new edges reach are
    // where the new part attaches.
    const auto is_new_node = [&](int node) {
      for (const Neighbour& next : adjacency[static_cast<size_t>(node)]) {
        if (!is_new_edge[static_cast<size_t>(next.edge)]) return false;
      }
      return true;
    };
    std::vector<int> cycle;
    std::vector<int> attach;
    for (int id : new_edges) {
      const GraphEdge& edge = edges[static_cast<size_t>(id)];
      for (int node : {edge.from_node, edge.to_node}) {
        std::vector<int>& list = is_new_node(node) ? cycle : attach;
        if (std::find(list.begin(), list.end(), node) == list.end()) {
          list.push_back(node);
        }
      }
    }
    if (attach.size() == 2) {
      const std::vector<int> path =
          ShortestPath(attach[0], attach[1], bridge, is_new_edge);
      cycle.insert(cycle.end(), path.begin(), path.end());
      if (path.empty()) attach.clear();
    } else {
      cycle.clear();
    }
    if (attach.size() != 2 || 2 * cycle.size() > component.size()) {
      return RunSolver(component, factors, {fixed});
    }
    Timer timer;
    std::vector<char> in_cycle(nodes.size(), 0);
    for (int node : cycle) in_cycle[static_cast<size_t>(node)] = 1;
    std::vector<int> cycle_factors;
    std::vector<int> cycle_nodes = cycle;
    std::vector<int> held;
    std::vector<char> listed = in_cycle;
    for (int id : factors) {
      const GraphEdge& edge = edges[static_cast<size_t>(id)];
      if (!in_cycle[static_cast<size_t>(edge.from_node)] &&
          !in_cycle[static_cast<size_t>(edge.to_node)]) {
        continue;
      }
      cycle_factors.push_back(id);
      for (int node : {edge.from_node, edge.to_node}) {
        if (listed[static_cast<size_t>(node)]) continue;
        listed[static_cast<size_t>(node)] = 1;
        cycle_nodes.push_back(node);
        held.push_back(node);
      }
    }
    if (in_cycle[static_cast<size_t>(fixed)]) held.push_back(fixed);
    double initial_cost = 0.0;
    for (int id : factors) initial_cost += EdgeCost(id);
    const SolveSummary first = RunSolver(cycle_nodes, cycle_factors, held);
    SolveSummary result = RunSolver(component, factors, {fixed});
    result.iterations += first.iterations;
    result.initial_cost = initial_cost;
    result.termination += " (after a solve of the " +
                          std::to_string(cycle.size()) +
                          " nodes of the new cycle)";
    result.time_s = timer.ElapsedSeconds();
    return result;
  }

  int NearestToOrigin(const std::vector<char>& inside) const {
    std::vector<char> seen(nodes.size(), 0);
    std::vector<int> frontier = {0};
    seen[0] = 1;
    for (size_t head = 0; head < frontier.size(); ++head) {
      const int node = frontier[head];
      if (inside[static_cast<size_t>(node)]) return node;
      for (const Neighbour& next : adjacency[static_cast<size_t>(node)]) {
        if (!seen[static_cast<size_t>(next.node)]) {
          seen[static_cast<size_t>(next.node)] = 1;
          frontier.push_back(next.node);
        }
      }
    }
    VGGT_SLAM_CHECK(false, "the graph is not connected to node 0");
  }
};

SubmapGraph::SubmapGraph(const BackendOptions& options) {
  std::string why;
  if (!options.Check(&why)) {
    VGGT_SLAM_THROW_INPUT("back-end options: " << why);
  }
  impl_ = std::make_unique<Impl>(options);
}

SubmapGraph::~SubmapGraph() = default;
SubmapGraph::SubmapGraph(SubmapGraph&&) noexcept = default;
SubmapGraph& SubmapGraph::operator=(SubmapGraph&&) noexcept = default;

SubmapUpdate SubmapGraph::AddSubmap(const SubmapPrediction& submap) {
  Impl& impl = *impl_;
  Timer total;
  const int submap_index = impl.ResolveSubmapIndex(submap);
  if (submap.is_loop_closure) {
    VGGT_SLAM_THROW_INPUT("submap " << submap_index
                                    << " is a loop-closure submap; add it "
                                       "with AddLoopClosureSubmap");
  }
  const bool first = impl.previous == nullptr;
  const size_t min_frames = first ? 1 : 2;
  if (submap.frames.size() < min_frames) {
    VGGT_SLAM_THROW_INPUT("submap " << submap_index << " has "
                                    << submap.frames.size() << " frames; "
                                    << (first ? "the first submap needs at "
                                                "least 1"
                                              : "a later submap needs the "
                                                "overlap frame and at least "
                                                "one new frame"));
  }
  for (size_t f = 0; f < submap.frames.size(); ++f) {
    CheckFrame(submap_index, static_cast<int>(f), submap.frames[f]);
  }
  if (!first) {
    const int expected = impl.previous->frame.keyframe_index;
    const int actual = submap.frames[0].keyframe_index;
    if (expected >= 0 && actual >= 0 && expected != actual) {
      VGGT_SLAM_THROW_INPUT(
          "submap " << submap_index << ", frame 0 is keyframe " << actual
                    << " but must be the overlap frame, "
                       "keyframe "
                    << expected << " (the previous submap's last)");
    }
  }

  SubmapUpdate update;
  update.submap_index = submap_index;
  Timer alignment_timer;
  const float threshold =
      ConfidenceThreshold(submap, impl.options.conf_threshold_percent);
  OverlapAlignment overlap;
  if (!first) {
    const GraphNode& previous_node = impl.nodes[impl.previous->node_id];
    OverlapView previous_view{&impl.previous->frame,
                              previous_node.confidence_threshold,
                              previous_node.submap_index,
                              previous_node.frame_index};
    OverlapView current_view{&submap.frames[0], threshold, submap_index, 0};
    overlap =
        AlignOverlap(previous_view, current_view, impl.EdgeAlignmentOptions());
  }
  update.alignment_time_s = alignment_timer.ElapsedSeconds();

  double new_cost = 0.0;
  for (size_t f = 0; f < submap.frames.size(); ++f) {
    const FramePrediction& frame = submap.frames[f];
    const int frame_index = static_cast<int>(f);
    if (f == 0) {
      const Eigen::Matrix4d world_from_node =
          first ? Eigen::Matrix4d::Identity()
                : Eigen::Matrix4d(impl.Value(impl.previous->node_id) *
                                  overlap.previous_from_current);
      const int node = impl.AddNode(
          submap_index, frame_index, frame, false, threshold, world_from_node);
      update.new_nodes.push_back(node);
      if (!first) {
        new_cost += impl.AddEdge(impl.previous->node_id,
                                 node,
                                 EdgeKind::kInter,
                                 overlap.previous_from_current,
                                 overlap,
                                 &update);
      }
      continue;
    }
    // Z = E_{i-1} E_i^-1 = cam_{i-1}_from_cam_i.
    const Eigen::Matrix4d measurement = NormalizeSl4(
        (submap.frames[f - 1].cam_from_world * frame.cam_from_world.inverse())
            .matrix(),
        FrameContext(submap_index, frame_index, frame));
    const int previous_node = update.new_nodes.back();
    const int node = impl.AddNode(submap_index,
                                  frame_index,
                                  frame,
                                  false,
                                  threshold,
                                  impl.Value(previous_node) * measurement);
    update.new_nodes.push_back(node);
    new_cost += impl.AddEdge(previous_node,
                             node,
                             EdgeKind::kIntra,
                             measurement,
                             OverlapAlignment(),
                             &update);
  }
  if (impl.previous == nullptr) {
    impl.previous = std::make_unique<Impl::PreviousFrame>();
  }
  impl.previous->frame = submap.frames.back();
  impl.previous->frame.rgb.clear();  // only geometry is needed for the edge
  impl.previous->node_id = update.new_nodes.back();
  ++impl.num_submaps;

  update.solve = impl.SolveAfter(update.new_edges, new_cost);
  update.total_time_s = total.ElapsedSeconds();
  return update;
}

SubmapUpdate SubmapGraph::AddLoopClosureSubmap(
    const SubmapPrediction& loop_submap,
    const LoopLink& query,
    const LoopLink& retrieved) {
  Impl& impl = *impl_;
  Timer total;
  const int submap_index = impl.ResolveSubmapIndex(loop_submap);
  if (loop_submap.frames.size() != 2) {
    VGGT_SLAM_THROW_INPUT("loop-closure submap "
                          << submap_index << " has "
                          << loop_submap.frames.size()
                          << " frames; expected 2 [query, retrieved]");
  }
  const LoopLink* links[2] = {&query, &retrieved};
  for (int f = 0; f < 2; ++f) {
    const FramePrediction& frame = loop_submap.frames[static_cast<size_t>(f)];
    CheckFrame(submap_index, f, frame);
    const LoopLink& link = *links[f];
    const char* role = f == 0 ? "query" : "retrieved";
    if (link.node_id < 0 || link.node_id >= num_nodes() ||
        link.frame == nullptr) {
      VGGT_SLAM_THROW_INPUT("loop-closure submap "
                            << submap_index << ": " << role << " node "
                            << link.node_id << " is not a node of the graph ("
                            << num_nodes()
                            << " nodes) or has no frame prediction");
    }
    const GraphNode& node = impl.nodes[static_cast<size_t>(link.node_id)];
    if (node.in_loop_closure_submap) {
      VGGT_SLAM_THROW_INPUT("loop-closure submap "
                            << submap_index << ": " << role << " node "
                            << link.node_id
                            << " belongs to a loop-closure submap; link to "
                               "nodes of regular submaps");
    }
    const int expected = node.keyframe_index;
    if (expected >= 0 &&
        ((frame.keyframe_index >= 0 && frame.keyframe_index != expected) ||
         (link.frame->keyframe_index >= 0 &&
          link.frame->keyframe_index != expected))) {
      VGGT_SLAM_THROW_INPUT(
          "loop-closure submap "
          << submap_index << ", frame " << f << ": " << role << " node "
          << link.node_id << " is keyframe " << expected
          << " but the frames given are keyframes " << frame.keyframe_index
          << " (LC frame) and " << link.frame->keyframe_index << " (link)");
    }
  }

  SubmapUpdate update;
  update.submap_index = submap_index;
  Timer alignment_timer;
  const float threshold =
      ConfidenceThreshold(loop_submap, impl.options.conf_threshold_percent);
  const GraphNode& query_node = impl.nodes[static_cast<size_t>(query.node_id)];
  const GraphNode& retrieved_node =
      impl.nodes[static_cast<size_t>(retrieved.node_id)];
  // Edge query -> LC frame 0: the query node's copy plays "previous".
  const OverlapAlignment query_edge = AlignOverlap(
      OverlapView{query.frame,
                  query_node.confidence_threshold,
                  query_node.submap_index,
                  query_node.frame_index},
      OverlapView{&loop_submap.frames[0], threshold, submap_index, 0},
      impl.EdgeAlignmentOptions());
  // Edge LC frame 1 -> retrieved: LC frame 1 plays "previous".
  AlignmentOptions retrieved_options = impl.EdgeAlignmentOptions();
  ++retrieved_options.seed;
  const OverlapAlignment retrieved_edge = AlignOverlap(
      OverlapView{&loop_submap.frames[1], threshold, submap_index, 1},
      OverlapView{retrieved.frame,
                  retrieved_node.confidence_threshold,
                  retrieved_node.submap_index,
                  retrieved_node.frame_index},
      retrieved_options);
  update.alignment_time_s = alignment_timer.ElapsedSeconds();

  const Eigen::Matrix4d intra =
      NormalizeSl4((loop_submap.frames[0].cam_from_world *
                    loop_submap.frames[1].cam_from_world.inverse())
                       .matrix(),
                   FrameContext(submap_index, 1, loop_submap.frames[1]));
  const Eigen::Matrix4d world_from_lc0 =
      impl.Value(query.node_id) * query_edge.previous_from_current;
  const int lc0 = impl.AddNode(
      submap_index, 0, loop_submap.frames[0], true, threshold, world_from_lc0);
  const int lc1 = impl.AddNode(submap_index,
                               1,
                               loop_submap.frames[1],
                               true,
                               threshold,
                               world_from_lc0 * intra);
  update.new_nodes = {lc0, lc1};
  double new_cost = impl.AddEdge(query.node_id,
                                 lc0,
                                 EdgeKind::kLoop,
                                 query_edge.previous_from_current,
                                 query_edge,
                                 &update);
  new_cost += impl.AddEdge(
      lc0, lc1, EdgeKind::kIntra, intra, OverlapAlignment(), &update);
  new_cost += impl.AddEdge(lc1,
                           retrieved.node_id,
                           EdgeKind::kLoop,
                           retrieved_edge.previous_from_current,
                           retrieved_edge,
                           &update);
  ++impl.num_submaps;
  update.solve = impl.SolveAfter(update.new_edges, new_cost);
  update.total_time_s = total.ElapsedSeconds();
  return update;
}

SolveSummary SubmapGraph::Optimize() { return impl_->SolveAll(); }

int SubmapGraph::num_nodes() const {
  return static_cast<int>(impl_->nodes.size());
}

int SubmapGraph::num_edges() const {
  return static_cast<int>(impl_->edges.size());
}

int SubmapGraph::num_submaps() const { return impl_->num_submaps; }

const GraphNode& SubmapGraph::node(int id) const {
  VGGT_SLAM_CHECK(id >= 0 && id < num_nodes(),
                  "node " << id << " out of range");
  return impl_->nodes[static_cast<size_t>(id)];
}

const GraphEdge& SubmapGraph::edge(int id) const {
  VGGT_SLAM_CHECK(id >= 0 && id < num_edges(),
                  "edge " << id << " out of range");
  return impl_->edges[static_cast<size_t>(id)];
}

int SubmapGraph::NodeOf(int submap_index, int frame_index) const {
  const auto found = impl_->submap_nodes.find(submap_index);
  if (found == impl_->submap_nodes.end() || frame_index < 0 ||
      frame_index >= static_cast<int>(found->second.size())) {
    VGGT_SLAM_THROW_INPUT("no node for frame " << frame_index << " of submap "
                                               << submap_index);
  }
  return found->second[static_cast<size_t>(frame_index)];
}

std::vector<int> SubmapGraph::NodesOfKeyframe(int keyframe_index) const {
  const auto found = impl_->keyframe_nodes.find(keyframe_index);
  return found == impl_->keyframe_nodes.end() ? std::vector<int>()
                                              : found->second;
}

Eigen::Matrix4d SubmapGraph::WorldFromNode(int id) const {
  node(id);  // range check
  return impl_->Value(id);
}

double SubmapGraph::TotalCost() const {
  double cost = 0.0;
  for (int id = 0; id < num_edges(); ++id) cost += impl_->EdgeCost(id);
  return cost;
}

const BackendOptions& SubmapGraph::options() const { return impl_->options; }

}  // namespace vggt_slam
