// End-to-end tests of `vggt-slam simulate`: the built binary on the shared
// TUM fr1 ground truths and the 7-Scenes RGB-D frames; its trajectories are
// scored with `vggt-slam evaluate` (evo's numbers), not with the simulator's
// own ATE.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "vggt_slam/io/trajectory.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

std::string Quoted(const fs::path& path) { return "'" + path.string() + "'"; }

testing::CommandResult Cli(const std::string& arguments) {
  return testing::RunCommand(Quoted(testing::CliPath()) + " " + arguments);
}

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// Sim(3) ATE rmse of `estimate` against `groundtruth` by `vggt-slam evaluate`.
double EvaluatedAte(const std::string& groundtruth_arguments,
                    const fs::path& estimate) {
  const fs::path report = estimate.parent_path() / "ate.json";
  const testing::CommandResult result = Cli(
      "evaluate " + groundtruth_arguments + " --estimate_path " +
      Quoted(estimate) + " --alignment sim3 --output_path " + Quoted(report));
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return ReadJson(report)["rmse"].get<double>();
}

// Acceptance 2: with --noise none every alignment recovers each of the six
// genuine fr1 trajectories exactly (the synthetic room is not planar).
class SimulateFr1Test : public ::testing::TestWithParam<const char*> {};

TEST_P(SimulateFr1Test, NoiseFreeRecoversTheTrajectory) {
  const std::string sequence = GetParam();
  const fs::path groundtruth = testing::SharedPath(
      "data/tum_fr1/rgbd_dataset_freiburg1_" + sequence + "/groundtruth.txt");
  for (const char* alignment : {"calib-scale", "sim3", "sl4-points"}) {
    const fs::path out = testing::MakeTempDir("simulate_fr1");
    const testing::CommandResult run =
        Cli("simulate --trajectory_path " + Quoted(groundtruth) +
            " --output_path " + Quoted(out) + " --noise none --alignment " +
            alignment + " --submap_size 32 --overwrite 1");
    ASSERT_EQ(run.exit_code, 0)
        << sequence << " " << alignment << ": " << run.err;
    const double ate = EvaluatedAte("--groundtruth_path " + Quoted(groundtruth),
                                    out / "trajectory_tum.txt");
    EXPECT_LT(ate, 1e-6) << sequence << " " << alignment;
    const nlohmann::json report = ReadJson(out / "report.json");
    // One estimated pose per keyframe, all of them evaluated.
    const Trajectory estimate = ReadTumTrajectory(out / "trajectory_tum.txt");
    EXPECT_EQ(static_cast<int>(estimate.size()),
              report["counts"]["keyframes"].get<int>());
    EXPECT_GT(estimate.size(), 20u) << sequence;
    std::printf("fr1/%s %s: %zu keyframes, %d loops, ATE %.3g m\n",
                sequence.c_str(),
                alignment,
                estimate.size(),
                report["counts"]["loops_added"].get<int>(),
                ate);
    fs::remove_all(out);
  }
}

INSTANTIATE_TEST_SUITE_P(
    SixSequences,
    SimulateFr1Test,
    ::testing::Values("360", "desk", "floor", "plant", "rpy", "xyz"));

TEST(SimulateCommandTest, SevenScenesRunsOnRealDepthAndImages) {
  const fs::path dataset = testing::SharedPath("data/sevenscenes_redkitchen");
  for (const char* noise : {"none", "vggt"}) {
    const fs::path out = testing::MakeTempDir("simulate_7scenes");
    const testing::CommandResult run =
        Cli("simulate --dataset_path " + Quoted(dataset) +
            " --dataset_format 7scenes --output_path " + Quoted(out) +
            " --noise " + noise + " --submap_size 8 --overwrite 1");
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const nlohmann::json report = ReadJson(out / "report.json");
    EXPECT_EQ(report["counts"]["frames"], 400);
    EXPECT_EQ(report["input"]["source"], "7scenes");
    EXPECT_EQ(report["options"]["simulator"]["keyframe_rule"], "auto");
    EXPECT_GE(report["counts"]["submaps"].get<int>(), 2);
    // Scored against the dataset's own pose files (stamps = frame numbers).
    const double ate =
        EvaluatedAte("--groundtruth_path " + Quoted(dataset) +
                         " --groundtruth_format 7scenes --format tum",
                     out / "trajectory_tum.txt");
    if (std::string(noise) == "none") {
      EXPECT_LT(ate, 1e-6);
    } else {
      EXPECT_GT(ate, 1e-4);
      EXPECT_LT(ate, 0.1);
    }
    fs::remove_all(out);
  }
}

TEST(SimulateCommandTest, ReportsEveryNoiseParameterAndPerSubmapTimes) {
  const fs::path groundtruth = testing::SharedPath(
      "data/tum_fr1/rgbd_dataset_freiburg1_xyz/groundtruth.txt");
  const fs::path out = testing::MakeTempDir("simulate_report");
  const testing::CommandResult run =
      Cli("simulate --trajectory_path " + Quoted(groundtruth) +
          " --output_path " + Quoted(out) +
          " --noise vggt --seed 3 --alignment sim3 --loop_closures 0");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("ate_sim3_rmse_m"), std::string::npos) << run.out;
  const nlohmann::json report = ReadJson(out / "report.json");
  const nlohmann::json& noise = report["options"]["simulator"]["noise"];
  EXPECT_EQ(noise["preset"], "vggt");
  for (const char* key : {"scale_log_sigma",
                          "focal_log_sigma",
                          "focal_aspect_log_sigma",
                          "rotation_step_sigma_deg",
                          "translation_step_sigma",
                          "focal_frame_log_sigma",
                          "depth_frame_log_sigma",
                          "depth_smooth_log_sigma",
                          "depth_pixel_log_sigma",
                          "depth_outlier_fraction",
                          "confidence_peak"}) {
    EXPECT_TRUE(noise.contains(key)) << key;
  }
  EXPECT_EQ(report["options"]["simulator"]["seed"], 3);
  EXPECT_EQ(report["options"]["backend"]["alignment"]["method"], "sim3");
  EXPECT_EQ(report["options"]["loop_closures"], false);
  EXPECT_EQ(report["counts"]["loops_added"], 0);
  EXPECT_GT(report["counts"]["loops_found"].get<int>(), 0);
  EXPECT_EQ(report["submaps"].size(),
            report["counts"]["submaps"].get<size_t>());
  for (const nlohmann::json& submap : report["submaps"]) {
    EXPECT_GE(submap["backend_time_s"].get<double>(), 0.0);
  }
  EXPECT_TRUE(report.contains("final_cost"));
  fs::remove_all(out);
}

TEST(SimulateCommandTest, RefusesANonEmptyOutputFolderWithoutOverwrite) {
  const fs::path groundtruth = testing::SharedPath(
      "data/tum_fr1/rgbd_dataset_freiburg1_xyz/groundtruth.txt");
  const fs::path out = testing::MakeTempDir("simulate_overwrite");
  std::ofstream(out / "keep.txt") << "x";
  const std::string command = "simulate --trajectory_path " +
                              Quoted(groundtruth) + " --output_path " +
                              Quoted(out) + " --submap_size 32";
  const testing::CommandResult refused = Cli(command);
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("--overwrite 1"), std::string::npos)
      << refused.err;
  EXPECT_FALSE(fs::exists(out / "trajectory_tum.txt"));
  const testing::CommandResult replaced = Cli(command + " --overwrite 1");
  EXPECT_EQ(replaced.exit_code, 0) << replaced.err;
  EXPECT_TRUE(fs::exists(out / "trajectory_tum.txt"));
  fs::remove_all(out);
}

TEST(SimulateCommandTest, UsageErrorsExitWithTwo) {
  const fs::path groundtruth = testing::SharedPath(
      "data/tum_fr1/rgbd_dataset_freiburg1_xyz/groundtruth.txt");
  const std::string out = Quoted(testing::MakeTempDir("simulate_usage"));
  EXPECT_EQ(Cli("simulate --output_path " + out).exit_code, 2);
  EXPECT_EQ(Cli("simulate --trajectory_path " + Quoted(groundtruth) +
                " --dataset_path " + Quoted(groundtruth.parent_path()) +
                " --output_path " + out)
                .exit_code,
            2);
  EXPECT_EQ(Cli("simulate --trajectory_path " + Quoted(groundtruth) +
                " --output_path " + out + " --alignment homography")
                .exit_code,
            2);
  EXPECT_EQ(Cli("simulate --trajectory_path " + Quoted(groundtruth) +
                " --output_path " + out + " --noise loud")
                .exit_code,
            2);
  const testing::CommandResult missing = Cli(
      "simulate --trajectory_path /nonexistent/gt.txt --output_path " + out);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("/nonexistent/gt.txt"), std::string::npos)
      << missing.err;
}

}  // namespace
}  // namespace vggt_slam
