// Timing of `evaluate` on 5,000-pose trajectories (acceptance: the whole CLI
// run under 0.2 s). Synthetic but realistic: 30 Hz estimate stamps against
// 30 Hz ground truth offset by 3 ms, a smooth 3-D path, a similarity between
// the frames and centimetre noise, seeded for repeatability.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "vggt_slam/eval/evaluate.h"
#include "vggt_slam/io/trajectory.h"

namespace vggt_slam {
namespace {

constexpr size_t kPoses = 5000;

Trajectory Path(size_t count,
                double stamp_offset_s,
                double noise_m,
                unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, noise_m);
  Trajectory trajectory;
  for (size_t i = 0; i < count; ++i) {
    const double t = static_cast<double>(i) / 30.0;
    trajectory.timestamps_s.push_back(1305031098.0 + t + stamp_offset_s);
    Rigid3d pose = Rigid3d::Identity();
    pose.linear() =
        Eigen::AngleAxisd(0.2 * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.translation() =
        Eigen::Vector3d(3.0 * std::sin(0.05 * t) + noise(random),
                        2.0 * std::cos(0.03 * t) + noise(random),
                        0.3 * std::sin(0.11 * t) + noise(random));
    trajectory.world_from_cam.push_back(pose);
  }
  return trajectory;
}

const Trajectory& Groundtruth() {
  static const Trajectory trajectory = Path(kPoses, 0.0, 0.0, 1);
  return trajectory;
}

const Trajectory& Estimate() {
  static const Trajectory trajectory = [] {
    Trajectory estimate = Path(kPoses, 0.003, 0.01, 2);
    Sim3d sim3;
    sim3.scale = 0.8;
    sim3.rotation =
        Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0).normalized())
            .toRotationMatrix();
    sim3.translation = Eigen::Vector3d(1, 2, 3);
    for (Rigid3d& pose : estimate.world_from_cam)
      pose = sim3.TransformPose(pose);
    return estimate;
  }();
  return trajectory;
}

EvaluationOptions Options(AssociationMethod association, bool rpe) {
  EvaluationOptions options;
  options.association = association;
  if (rpe) options.rpe_delta = 1;
  return options;
}

void BM_EvaluateInMemory(benchmark::State& state) {
  const EvaluationOptions options = Options(
      state.range(0) ? AssociationMethod::kTum : AssociationMethod::kEvo,
      state.range(1));
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        EvaluateTrajectories(options, Groundtruth(), Estimate()));
  }
}
BENCHMARK(BM_EvaluateInMemory)
    ->ArgNames({"tum", "rpe"})
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Unit(benchmark::kMillisecond);

// Reading both TUM files plus evaluation: what the CLI does besides printing.
void BM_EvaluateFiles(benchmark::State& state) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const auto groundtruth = dir / "vggt_slam_bench_groundtruth.txt";
  const auto estimate = dir / "vggt_slam_bench_estimate.txt";
  WriteTumTrajectory(groundtruth, Groundtruth());
  WriteTumTrajectory(estimate, Estimate());
  const EvaluationOptions options = Options(AssociationMethod::kEvo, false);
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        EvaluateTrajectoryFiles(options, groundtruth, estimate));
  }
  std::filesystem::remove(groundtruth);
  std::filesystem::remove(estimate);
}
BENCHMARK(BM_EvaluateFiles)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vggt_slam

BENCHMARK_MAIN();
