#include "vggt_slam/pipeline/simulate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

// `laps` around a circle of radius 1.2 m looking outwards, a pose every 2
// degrees.
Trajectory Circle(double laps) {
  Trajectory trajectory;
  for (int i = 0; i < static_cast<int>(laps * 180); ++i) {
    const double theta = i * M_PI / 90.0;
    Rigid3d pose = Rigid3d::Identity();
    pose.linear().col(0) =
        Eigen::Vector3d(-std::sin(theta), std::cos(theta), 0);
    pose.linear().col(1) = Eigen::Vector3d(0, 0, 1);
    pose.linear().col(2) = Eigen::Vector3d(std::cos(theta), std::sin(theta), 0);
    pose.translation() = Eigen::Vector3d(1.2 * std::cos(theta),
                                         1.2 * std::sin(theta),
                                         0.1 * std::sin(3 * theta));
    trajectory.timestamps_s.push_back(0.1 * i);
    trajectory.world_from_cam.push_back(pose);
  }
  return trajectory;
}

// A camera sliding 3 m along a wall 2.5 m in front of it, turning a little:
// every pixel sees the plane z = 2.5.
Trajectory AlongAWall() {
  Trajectory trajectory;
  for (int i = 0; i < 100; ++i) {
    const double s = i / 99.0;
    Rigid3d pose = Rigid3d::Identity();
    pose.linear() =
        (Eigen::AngleAxisd(0.08 * std::sin(6 * s), Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(0.05 * std::cos(4 * s), Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    pose.translation() =
        Eigen::Vector3d(3.0 * s, 0.2 * std::sin(5 * s), 0.1 * s);
    trajectory.timestamps_s.push_back(i);
    trajectory.world_from_cam.push_back(pose);
  }
  return trajectory;
}

struct SimRun {
  SimRun(const Trajectory& trajectory,
         const SyntheticScene& scene,
         const SimNoiseOptions& noise,
         int submap_size,
         uint64_t seed = 0)
      : sequence(SimSequence::FromTrajectory(
            trajectory, scene, TumDefaultIntrinsics(), 640, 480)),
        simulator(sequence, Options(noise, submap_size, seed)) {}
  static SubmapSimulatorOptions Options(const SimNoiseOptions& noise,
                                        int submap_size,
                                        uint64_t seed) {
    SubmapSimulatorOptions options;
    options.noise = noise;
    options.submap_size = submap_size;
    options.seed = seed;
    return options;
  }
  SimulationResult Solve(
      AlignmentMethod method,
      bool loops,
      DegeneratePolicy policy = DegeneratePolicy::kError) const {
    BackendOptions backend;
    backend.alignment.method = method;
    backend.alignment.degenerate_policy = policy;
    return RunSimulation(simulator, backend, loops);
  }
  SimSequence sequence;
  SubmapSimulator simulator;
};

SyntheticScene Wall() {
  SyntheticScene scene;
  scene.AddPlane(Eigen::Vector3d::UnitZ(), 2.5);
  return scene;
}

// Independent ATE: Umeyama Sim(3) of the estimated keyframe positions onto
// the trajectory's own poses at the same stamps.
double SimAte(const SimulationResult& result, const Trajectory& truth) {
  const size_t n = result.estimate.size();
  Eigen::Matrix3Xd estimate(3, n), reference(3, n);
  for (size_t i = 0; i < n; ++i) {
    const auto it = std::find(truth.timestamps_s.begin(),
                              truth.timestamps_s.end(),
                              result.estimate.timestamps_s[i]);
    EXPECT_NE(it, truth.timestamps_s.end());
    reference.col(i) =
        truth.world_from_cam[it - truth.timestamps_s.begin()].translation();
    estimate.col(i) = result.estimate.world_from_cam[i].translation();
  }
  const Sim3d alignment = EstimateSimilarity(estimate, reference, true);
  double square = 0.0;
  for (size_t i = 0; i < n; ++i) {
    square += (alignment * Eigen::Vector3d(estimate.col(i)) - reference.col(i))
                  .squaredNorm();
  }
  return std::sqrt(square / n);
}

TEST(RunSimulationTest, NoiseFreeRecoversTheTrajectoryWithEveryAlignment) {
  const Trajectory truth = Circle(1.3);
  const SimRun run(truth,
                   MakeRoomAroundTrajectory(truth.world_from_cam),
                   SimNoiseOptions::None(),
                   8);
  for (AlignmentMethod method : {AlignmentMethod::kCalibScale,
                                 AlignmentMethod::kSim3,
                                 AlignmentMethod::kSl4Points}) {
    for (bool loops : {false, true}) {
      const SimulationResult result = run.Solve(method, loops);
      EXPECT_EQ(result.estimate.size(), run.simulator.keyframes().size());
      EXPECT_LT(SimAte(result, truth), 1e-6) << AlignmentMethodName(method);
      EXPECT_LT(result.ate_rmse_m, 1e-6);
      EXPECT_EQ(result.num_degenerate_edges, 0);
      EXPECT_EQ(result.num_loops_added,
                loops ? static_cast<int>(run.simulator.loops().size()) : 0);
      EXPECT_LT(result.final_cost, 1e-9);
    }
  }
  EXPECT_FALSE(run.simulator.loops().empty());
}

// Acceptance 4: facing one wall, sl4-points has no unique answer and says
// so; calib-scale keeps its usual accuracy.
TEST(RunSimulationTest, PlanarSceneDefeatsSl4PointsButNotCalibScale) {
  const Trajectory truth = AlongAWall();
  const SimRun exact(truth, Wall(), SimNoiseOptions::None(), 4);
  ASSERT_GE(exact.simulator.num_submaps(), 4);
  try {
    exact.Solve(AlignmentMethod::kSl4Points, false);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("degenerate"), std::string::npos)
        << error.what();
  }
  const SimulationResult flagged = exact.Solve(
      AlignmentMethod::kSl4Points, false, DegeneratePolicy::kUseEstimate);
  EXPECT_EQ(flagged.num_degenerate_edges, exact.simulator.num_submaps() - 1);
  EXPECT_LT(exact.Solve(AlignmentMethod::kCalibScale, false).ate_rmse_m, 1e-6);

  // With VGGT-like noise calib-scale is as accurate facing the wall as in a
  // furnished room along the same path.
  const SimRun planar(truth, Wall(), SimNoiseOptions::Vggt(), 4, 1);
  const SimRun room(truth,
                    MakeRoomAroundTrajectory(truth.world_from_cam),
                    SimNoiseOptions::Vggt(),
                    4,
                    1);
  const double planar_ate =
      planar.Solve(AlignmentMethod::kCalibScale, false).ate_rmse_m;
  const double room_ate =
      room.Solve(AlignmentMethod::kCalibScale, false).ate_rmse_m;
  std::printf("calib-scale ATE facing a wall %.4f m, in a room %.4f m\n",
              planar_ate,
              room_ate);
  EXPECT_LT(planar_ate, 2.0 * room_ate + 0.005)
      << planar_ate << " vs " << room_ate;
  EXPECT_LT(planar_ate, 0.05);
}

// Acceptance 5: on a drifting two-lap loop the accepted loop closures at
// least halve the ATE.
TEST(RunSimulationTest, LoopClosuresCutTheDriftOfALoop) {
  const Trajectory truth = Circle(2.0);
  const SyntheticScene scene = MakeRoomAroundTrajectory(truth.world_from_cam);
  for (uint64_t seed : {0, 1, 2}) {
    const SimRun run(truth, scene, SimNoiseOptions::Vggt(), 8, seed);
    ASSERT_FALSE(run.simulator.loops().empty());
    const SimulationResult open =
        run.Solve(AlignmentMethod::kCalibScale, false);
    const SimulationResult closed =
        run.Solve(AlignmentMethod::kCalibScale, true);
    EXPECT_GT(closed.num_loops_added, 0);
    std::printf("seed %d: ATE without loops %.4f m, with %d loops %.4f m\n",
                static_cast<int>(seed),
                open.ate_rmse_m,
                closed.num_loops_added,
                closed.ate_rmse_m);
    EXPECT_LT(closed.ate_rmse_m, 0.5 * open.ate_rmse_m)
        << "seed " << seed << ": " << closed.ate_rmse_m << " vs "
        << open.ate_rmse_m;
  }
}

TEST(SimulateTest, WritesTrajectoryAndReportAndGuardsTheOutputFolder) {
  const fs::path dir = testing::MakeTempDir("simulate");
  const fs::path gt = dir / "gt.txt";
  {
    std::ofstream out(gt);
    const Trajectory truth = Circle(0.4);
    for (size_t i = 0; i < truth.size(); ++i) {
      const Eigen::Quaterniond q(truth.world_from_cam[i].linear());
      const Eigen::Vector3d t = truth.world_from_cam[i].translation();
      out << 1000 + truth.timestamps_s[i] << " " << t.x() << " " << t.y() << " "
          << t.z() << " " << q.x() << " " << q.y() << " " << q.z() << " "
          << q.w() << "\n";
    }
  }
  SimulateOptions options;
  options.trajectory_path = gt;
  options.output_path = dir / "out";
  options.simulator.submap_size = 4;
  const SimulationResult result = Simulate(options);
  EXPECT_TRUE(fs::exists(dir / "out" / "trajectory_tum.txt"));
  std::ifstream in(dir / "out" / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_EQ(report["counts"]["keyframes"], result.num_keyframes);
  EXPECT_EQ(report["counts"]["submaps"], result.num_submaps);
  EXPECT_EQ(report["options"]["simulator"]["noise"]["preset"], "none");
  EXPECT_EQ(report["options"]["backend"]["alignment"]["method"], "calib-scale");
  EXPECT_EQ(report["submaps"].size(), result.submaps.size());
  EXPECT_TRUE(report["submaps"][0].contains("backend_time_s"));
  EXPECT_TRUE(report.contains("final_cost"));
  EXPECT_LT(report["ate_sim3_m"]["rmse"].get<double>(), 1e-6);
  // The folder is now non-empty: refused without overwrite.
  try {
    Simulate(options);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("--overwrite 1"),
              std::string::npos)
        << error.what();
  }
  options.overwrite = true;
  EXPECT_NO_THROW(Simulate(options));
  options.dataset_path = dir;
  EXPECT_THROW(Simulate(options), InputError);  // both inputs given
  fs::remove_all(dir);
}

}  // namespace
}  // namespace vggt_slam
