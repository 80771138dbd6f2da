// Back-end time per submap while the SL(4) graph grows (issue 3, acceptance
// 6): a camera circles a room lap after lap, submaps of 16 new keyframes,
// VGGT-like drift inside each submap, and a loop-closure submap every 20
// regular submaps linking the newest keyframe to the same place one lap
// earlier. Reports median / p95 / max of the time spent in
// SubmapGraph::Add* for regular and loop-closing submaps, cumulatively up to
// 500, 2000 and 5000 keyframe nodes, for analytic and autodiff Jacobians.
//
// Not a Google Benchmark: one long growing run per configuration.
//   backend_benchmark [--max_nodes 5000] [--jacobians analytic|autodiff|both]
//                     [--image_width 32] [--loop_target lap|start]
//                     [--whole_graph 0|1] [--engine block|ceres|both]
// Goals on the 2-core development machine: median < 1 ms for submaps without
// a loop, < 150 ms for a loop-closing submap at 2000 nodes.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "timing.h"
#include "vggt_slam/backend/submap_graph.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kSubmapSize = 16;        // METHOD.md default
constexpr int kKeyframesPerLap = 40;   // 9 degrees between keyframes
constexpr int kLoopEverySubmaps = 20;  // the "loop every ~20"
constexpr double kDriftRad = 0.003;    // per intra edge, growing in a submap

struct Settings {
  int max_nodes = 5000;
  int image_width = 32;
  int image_height = 24;
  bool analytic = true;
  bool autodiff = true;
  // Where loops go: "lap" = the same place one lap earlier (the cycle is one
  // lap long), "start" = the same place on the first lap (the cycle spans
  // the whole trajectory: the worst case, every node is re-solved).
  std::string loop_target = "lap";
  bool whole_graph = false;  // SolverOptions::restrict_to_cycles = false
  // SolverOptions::engine: block-sparse, Ceres, or both in the same run.
  std::vector<SolverEngine> engines = {SolverEngine::kBlockSparse};
};

Rigid3d WorldFromCam(int keyframe) {
  const double angle = 2.0 * kPi * keyframe / kKeyframesPerLap;
  Rigid3d pose = Rigid3d::Identity();
  pose.translation() = Eigen::Vector3d(3.0 * std::cos(angle),
                                       3.0 * std::sin(angle),
                                       0.2 * std::sin(3.0 * angle));
  pose.linear() = (Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  return pose;
}

// A perfect network's prediction of `keyframes` as one submap, plus a
// rotation drift that grows along the submap.
SubmapPrediction Predict(const Settings& settings,
                         int submap_index,
                         const std::vector<int>& keyframes,
                         bool is_loop_closure) {
  SubmapPrediction submap;
  submap.submap_index = submap_index;
  submap.is_loop_closure = is_loop_closure;
  const double scale = 0.6 + 0.1 * (submap_index % 5);
  const Rigid3d first_from_world = WorldFromCam(keyframes.front()).inverse();
  Eigen::Matrix3d intrinsics = Eigen::Matrix3d::Identity();
  intrinsics(0, 0) = intrinsics(1, 1) = 0.8 * settings.image_width;
  intrinsics(0, 2) = settings.image_width / 2.0;
  intrinsics(1, 2) = settings.image_height / 2.0;
  const double drift = is_loop_closure ? 0.0 : kDriftRad;
  for (size_t i = 0; i < keyframes.size(); ++i) {
    FramePrediction frame;
    frame.keyframe_index = keyframes[i];
    frame.intrinsics = intrinsics;
    Rigid3d first_from_cam = first_from_world * WorldFromCam(keyframes[i]);
    first_from_cam.linear() = Eigen::AngleAxisd(drift * static_cast<double>(i),
                                                Eigen::Vector3d::UnitY())
                                  .toRotationMatrix() *
                              first_from_cam.linear();
    first_from_cam.translation() *= scale;
    frame.cam_from_world = first_from_cam.inverse();
    frame.depth.resize(settings.image_height, settings.image_width);
    frame.confidence.resize(settings.image_height, settings.image_width);
    for (int v = 0; v < settings.image_height; ++v) {
      for (int u = 0; u < settings.image_width; ++u) {
        frame.depth(v, u) = static_cast<float>(
            scale *
            (2.0 + 0.3 * std::sin(0.3 * u + keyframes[i]) * std::cos(0.2 * v)));
        frame.confidence(v, u) = 1.0f + static_cast<float>((u + 3 * v) % 9);
      }
    }
    submap.frames.push_back(std::move(frame));
  }
  return submap;
}

struct Stats {
  double median_ms = 0.0;
  double p95_ms = 0.0;
  double max_ms = 0.0;
  size_t count = 0;
};

Stats Summarise(std::vector<double> seconds) {
  Stats stats;
  stats.count = seconds.size();
  if (seconds.empty()) return stats;
  std::sort(seconds.begin(), seconds.end());
  auto at = [&](double q) {
    const size_t index = static_cast<size_t>(std::min<double>(
        seconds.size() - 1,
        std::ceil(q * static_cast<double>(seconds.size())) - 1));
    return 1e3 * seconds[index];
  };
  stats.median_ms =
      1e3 * (seconds.size() % 2 == 1 ? seconds[seconds.size() / 2]
                                     : 0.5 * (seconds[seconds.size() / 2 - 1] +
                                              seconds[seconds.size() / 2]));
  stats.p95_ms = at(0.95);
  stats.max_ms = 1e3 * seconds.back();
  return stats;
}

struct Sample {
  int nodes_after = 0;
  bool loop = false;
  double total_s = 0.0;  // wall
  double cpu_s = 0.0;
  double alignment_s = 0.0;
  double solve_s = 0.0;
  int iterations = 0;
};

std::vector<Sample> Run(const Settings& settings,
                        JacobianMode jacobians,
                        SolverEngine engine) {
  BackendOptions options;
  options.jacobians = jacobians;
  options.solver.engine = engine;
  options.solver.restrict_to_cycles = !settings.whole_graph;
  SubmapGraph graph(options);
  std::vector<SubmapPrediction> regular;
  std::map<int, size_t> regular_of_submap;  // submap index -> regular[]
  std::vector<Sample> samples;
  int next_keyframe = 0;
  int submap_index = 0;
  while (graph.num_nodes() < settings.max_nodes) {
    std::vector<int> keyframes;
    if (!regular.empty()) keyframes.push_back(next_keyframe - 1);
    for (int k = 0; k < kSubmapSize; ++k) keyframes.push_back(next_keyframe++);
    regular_of_submap[submap_index] = regular.size();
    regular.push_back(Predict(settings, submap_index++, keyframes, false));
    double cpu = bench::CpuSeconds();
    const SubmapUpdate update = graph.AddSubmap(regular.back());
    cpu = bench::CpuSeconds() - cpu;
    samples.push_back({graph.num_nodes(),
                       false,
                       update.total_time_s,
                       cpu,
                       update.alignment_time_s,
                       update.solve.time_s,
                       update.solve.iterations});
    if (regular.size() % kLoopEverySubmaps != 0) continue;
    // Close a loop: the newest keyframe and the same place one lap earlier.
    const int query_keyframe = keyframes.back();
    const int retrieved_keyframe = settings.loop_target == "start"
                                       ? query_keyframe % kKeyframesPerLap
                                       : query_keyframe - kKeyframesPerLap;
    const SubmapPrediction& query_submap = regular.back();
    const int retrieved_node =
        graph.NodesOfKeyframe(retrieved_keyframe).front();
    const GraphNode& node = graph.node(retrieved_node);
    const SubmapPrediction& retrieved_submap =
        regular[regular_of_submap.at(node.submap_index)];
    const SubmapPrediction loop = Predict(
        settings, submap_index++, {query_keyframe, retrieved_keyframe}, true);
    cpu = bench::CpuSeconds();
    const SubmapUpdate closed = graph.AddLoopClosureSubmap(
        loop,
        {graph.NodesOfKeyframe(query_keyframe).front(),
         &query_submap.frames.back()},
        {retrieved_node,
         &retrieved_submap.frames[static_cast<size_t>(node.frame_index)]});
    cpu = bench::CpuSeconds() - cpu;
    samples.push_back({graph.num_nodes(),
                       true,
                       closed.total_time_s,
                       cpu,
                       closed.alignment_time_s,
                       closed.solve.time_s,
                       closed.solve.iterations});
  }
  return samples;
}

void Report(const std::string& label, const std::vector<Sample>& samples) {
  std::printf("\n### %s\n\n", label.c_str());
  std::printf(
      "| nodes | clock | regular submaps: n, median / p95 / max ms | loop "
      "submaps: n, median / p95 / max ms | last loop: nodes, ms, LM "
      "iterations "
      "|\n|---|---|---|---|---|\n");
  for (int checkpoint : {500, 2000, 5000}) {
    for (bool cpu : {false, true}) {
      std::vector<double> regular;
      std::vector<double> loops;
      const Sample* last_loop = nullptr;
      for (const Sample& sample : samples) {
        if (sample.nodes_after > checkpoint) break;
        (sample.loop ? loops : regular)
            .push_back(cpu ? sample.cpu_s : sample.total_s);
        if (sample.loop) last_loop = &sample;
      }
      if (regular.empty()) continue;
      const Stats r = Summarise(regular);
      const Stats l = Summarise(loops);
      std::printf(
          "| %d | %s | %zu, %.3f / %.3f / %.3f | %zu, %.1f / %.1f / %.1f | ",
          checkpoint,
          cpu ? "cpu" : "wall",
          r.count,
          r.median_ms,
          r.p95_ms,
          r.max_ms,
          l.count,
          l.median_ms,
          l.p95_ms,
          l.max_ms);
      if (last_loop != nullptr) {
        std::printf("%d, %.1f, %d |\n",
                    last_loop->nodes_after,
                    1e3 * (cpu ? last_loop->cpu_s : last_loop->total_s),
                    last_loop->iterations);
      } else {
        std::printf("- |\n");
      }
    }
  }
  std::vector<double> alignment;
  for (const Sample& sample : samples) {
    if (!sample.loop) alignment.push_back(sample.alignment_s);
  }
  const Stats a = Summarise(alignment);
  std::printf(
      "\nof which threshold + scale estimation (regular submaps, %d frames "
      "of the benchmark's image size, wall): median %.3f ms\n",
      kSubmapSize + 1,
      a.median_ms);
}

// The per-submap cost that depends on the image size rather than the graph:
// the confidence percentile over all frames and the overlap scale, at
// VGGT's 518 x 392 grid.
void ReportFullResolutionAlignment() {
  Settings settings;
  settings.image_width = 518;
  settings.image_height = 392;
  std::vector<int> first(kSubmapSize);
  std::vector<int> second(kSubmapSize + 1);
  for (int k = 0; k < kSubmapSize; ++k) first[static_cast<size_t>(k)] = k;
  for (int k = 0; k <= kSubmapSize; ++k) {
    second[static_cast<size_t>(k)] = kSubmapSize - 1 + k;
  }
  const SubmapPrediction a = Predict(settings, 0, first, false);
  const SubmapPrediction b = Predict(settings, 1, second, false);
  std::vector<double> seconds;
  std::vector<double> cpu_seconds;
  for (int trial = 0; trial < 5; ++trial) {
    SubmapGraph graph;
    graph.AddSubmap(a);
    const double cpu = bench::CpuSeconds();
    seconds.push_back(graph.AddSubmap(b).alignment_time_s);
    cpu_seconds.push_back(bench::CpuSeconds() - cpu);
  }
  std::printf(
      "\nthreshold + scale estimation at 518x392 (17 frames): median %.1f ms "
      "wall, %.1f ms cpu (whole AddSubmap) over 5 runs\n",
      Summarise(seconds).median_ms,
      Summarise(cpu_seconds).median_ms);
}

Settings Parse(int argc, char** argv) {
  Settings settings;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const std::string value = argv[i + 1];
    if (flag == "--max_nodes") {
      settings.max_nodes = std::atoi(value.c_str());
    } else if (flag == "--image_width") {
      settings.image_width = std::atoi(value.c_str());
      settings.image_height = settings.image_width * 3 / 4;
    } else if (flag == "--loop_target") {
      settings.loop_target = value;
    } else if (flag == "--whole_graph") {
      settings.whole_graph = value == "1";
    } else if (flag == "--engine") {
      settings.engines.clear();
      if (value != "ceres")
        settings.engines.push_back(SolverEngine::kBlockSparse);
      if (value != "block") settings.engines.push_back(SolverEngine::kCeres);
    } else if (flag == "--jacobians") {
      settings.analytic = value != "autodiff";
      settings.autodiff = value != "analytic";
    } else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      std::exit(2);
    }
  }
  return settings;
}

}  // namespace
}  // namespace vggt_slam

int main(int argc, char** argv) {
  using namespace vggt_slam;
  const Settings settings = Parse(argc, argv);
  std::printf(
      "# Back-end time per submap (submaps of %d new keyframes, a loop every "
      "%d submaps to the %s, %s, %dx%d frames, 1 thread)\n",
      kSubmapSize,
      kLoopEverySubmaps,
      settings.loop_target == "start" ? "first lap" : "previous lap",
      settings.whole_graph ? "whole graph re-solved" : "cycles re-solved",
      settings.image_width,
      settings.image_height);
  for (const SolverEngine engine : settings.engines) {
    const std::string name = SolverEngineName(engine);
    if (settings.analytic) {
      Report(name + " engine, analytic Jacobians",
             Run(settings, JacobianMode::kAnalytic, engine));
    }
    if (settings.autodiff) {
      Report(name + " engine, autodiff Jacobians",
             Run(settings, JacobianMode::kAutoDiff, engine));
    }
  }
  ReportFullResolutionAlignment();
  return 0;
}
