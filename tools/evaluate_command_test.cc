// End-to-end tests of `vggt-slam evaluate`: the built binary on real and
// deliberately broken trajectory files, checking output, messages and exit
// codes (0 ok, 1 bad input, 2 bad usage).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

std::string Quoted(const fs::path& path) { return "'" + path.string() + "'"; }

std::string EvoData(const std::string& name) {
  return Quoted(testing::SharedPath("data/evo_test_data/" + name));
}

testing::CommandResult Evaluate(const std::string& arguments) {
  return testing::RunCommand(Quoted(testing::CliPath()) + " evaluate " +
                             arguments);
}

// A valid TUM trajectory: 20 poses on a circle, one per second from t = 0.
std::string CircleLines(int count = 20) {
  std::ostringstream out;
  out << "# timestamp tx ty tz qx qy qz qw\n";
  for (int i = 0; i < count; ++i) {
    const double angle = 0.3 * i;
    out << i << " " << std::cos(angle) << " " << std::sin(angle)
        << " 0 0 0 0 1\n";
  }
  return out.str();
}

fs::path WriteFile(const std::string& name, const std::string& text) {
  const fs::path path = testing::MakeTempDir("evaluate_cli") / name;
  std::ofstream(path) << text;
  return path;
}

// Runs the circle ground truth against `estimate_text`.
testing::CommandResult EvaluateAgainstCircle(
    const std::string& estimate_text,
    const std::string& extra = "",
    fs::path* estimate_path = nullptr) {
  const fs::path groundtruth = WriteFile("groundtruth.txt", CircleLines());
  const fs::path estimate = WriteFile("estimate.txt", estimate_text);
  if (estimate_path) *estimate_path = estimate;
  return Evaluate("--groundtruth_path " + Quoted(groundtruth) +
                  " --estimate_path " + Quoted(estimate) + " " + extra);
}

// Replaces line `line_number` (1-based, counting the header) of the circle.
std::string CircleWithLine(int line_number, const std::string& replacement) {
  std::istringstream in(CircleLines());
  std::ostringstream out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    out << (n == line_number ? replacement : line) << '\n';
  }
  return out.str();
}

void ExpectOneLineError(const testing::CommandResult& result, int exit_code) {
  EXPECT_EQ(result.exit_code, exit_code) << result.err;
  ASSERT_FALSE(result.err.empty());
  EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1)
      << result.err;
}

// Acceptance 1 through the CLI, with the printed digits of evo's table.
TEST(EvaluateCommand, Fr2DeskSe3PrintsEvoNumbers) {
  const auto result = Evaluate(
      "--groundtruth_path " + EvoData("fr2_desk_groundtruth.txt") +
      " --estimate_path " + EvoData("fr2_desk_ORB.txt") + " --alignment se3");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  for (const char* row : {"     pairs\t2174\n",
                          "      rmse\t0.008119\n",
                          "      mean\t0.007492\n",
                          "    median\t0.007415\n",
                          "       std\t0.003129\n",
                          "       min\t0.000350\n",
                          "       max\t0.024300\n",
                          "       sse\t0.143305\n"}) {
    EXPECT_THAT(result.out, HasSubstr(row));
  }
  // The ground truth repeats one timestamp: a warning on stderr, not stdout.
  EXPECT_THAT(result.err, HasSubstr("warning: "));
  EXPECT_THAT(result.err,
              HasSubstr("fr2_desk_groundtruth.txt:10863 repeats timestamp"));
  EXPECT_THAT(result.out, Not(HasSubstr("warning")));
}

TEST(EvaluateCommand, TumAssociationPrintsEvaluateAtePyNumbers) {
  const auto result =
      Evaluate("--groundtruth_path " + EvoData("fr2_desk_groundtruth.txt") +
               " --estimate_path " + EvoData("fr2_desk_ORB.txt") +
               " --alignment se3 --association tum");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_THAT(result.out, HasSubstr("     pairs\t2223\n"));
  EXPECT_THAT(result.out, HasSubstr("      rmse\t0.008144\n"));
  EXPECT_THAT(result.out, HasSubstr("max_time_diff 0.02 s"));
}

TEST(EvaluateCommand, KittiWithRpeInMetresMatchesEvo) {
  const auto result = Evaluate(
      "--groundtruth_path " + EvoData("KITTI_00_gt.txt") + " --estimate_path " +
      EvoData("KITTI_00_ORB.txt") +
      " --format kitti --alignment se3 --rpe_delta 10 --rpe_unit meters");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_THAT(result.out, HasSubstr("      rmse\t1.303450\n"));
  // evo res_files/orb_rpe.zip: rmse 0.22626134329310163, mean
  // 0.16901737200653275.
  EXPECT_THAT(result.out, HasSubstr("RPE for delta = 10 (meters)"));
  EXPECT_THAT(result.out, HasSubstr("      rmse\t0.226261\t"));
  EXPECT_THAT(result.out, HasSubstr("      mean\t0.169017\t"));
}

TEST(EvaluateCommand, WritesJsonReportAndPlot) {
  const fs::path dir = testing::MakeTempDir("evaluate_outputs");
  const auto result = Evaluate(
      "--groundtruth_path " +
      Quoted(testing::SharedPath(
          "data/tum_fr1/rgbd_dataset_freiburg1_xyz/groundtruth.txt")) +
      " --estimate_path " +
      Quoted(testing::SharedPath(
          "data/tum_fr1/rgbd_dataset_freiburg1_xyz/rgbdslam_estimate.txt")) +
      " --rpe_delta 1 --output_path " + Quoted(dir / "report.json") +
      " --plot_path " + Quoted(dir / "trajectory.png"));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::ifstream in(dir / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  // EXPECTED_ATE.md §2, fr1_xyz Sim(3) (the default alignment).
  EXPECT_EQ(report.at("pairs").get<int>(), 785);
  EXPECT_NEAR(report.at("rmse").get<double>(), 0.013389, 5e-7);
  EXPECT_NEAR(report.at("scale").get<double>(), 1.008001, 5e-7);
  for (const char* key : {"mean", "median", "std", "min", "max", "sse"}) {
    EXPECT_TRUE(report.at(key).is_number()) << key;
  }
  EXPECT_EQ(report.at("alignment").at("method"), "sim3");
  EXPECT_EQ(report.at("rpe").at("pairs").get<int>(), 784);
  EXPECT_GT(fs::file_size(dir / "trajectory.png"), 10000u);
  std::ifstream png(dir / "trajectory.png", std::ios::binary);
  char signature[8] = {};
  png.read(signature, 8);
  EXPECT_EQ(std::string(signature + 1, 3), "PNG");
}

TEST(EvaluateCommand, SevenScenesGroundTruthWithTumEstimate) {
  // The estimate repeats frame 0..9 positions of redkitchen as a TUM file
  // with frame numbers as stamps.
  std::ostringstream estimate;
  for (int i = 0; i < 10; ++i) {
    std::ifstream pose(
        testing::SharedPath("data/sevenscenes_redkitchen/frame-00000" +
                            std::to_string(i) + ".pose.txt"));
    double m[16];
    for (double& v : m) pose >> v;
    estimate.precision(17);
    estimate << i << " " << m[3] << " " << m[7] << " " << m[11] << " 0 0 0 1\n";
  }
  const fs::path path = WriteFile("estimate.txt", estimate.str());
  const auto result =
      Evaluate("--groundtruth_path " +
               Quoted(testing::SharedPath("data/sevenscenes_redkitchen")) +
               " --groundtruth_format 7scenes --estimate_path " + Quoted(path) +
               " --alignment none");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_THAT(result.out, HasSubstr("     pairs\t10\n"));
  EXPECT_THAT(result.out, HasSubstr("      rmse\t0.000000\n"));
}

// Acceptance 5: one case per kind of bad input.
TEST(EvaluateCommand, NonNumericFieldNamesFileAndLine) {
  fs::path estimate;
  const auto result = EvaluateAgainstCircle(
      CircleWithLine(4, "2 0.5 abc 0 0 0 0 1"), "", &estimate);
  ExpectOneLineError(result, 1);
  EXPECT_THAT(result.err,
              HasSubstr("vggt-slam evaluate: error: " + estimate.string() +
                        ":4: column 3 ('abc') is not a finite number"));
}

TEST(EvaluateCommand, WrongColumnCountNamesFileAndLine) {
  fs::path estimate;
  const auto result = EvaluateAgainstCircle(
      CircleWithLine(6, "4 0.5 0.1 0 0 0 1"), "", &estimate);
  ExpectOneLineError(result, 1);
  EXPECT_THAT(result.err,
              HasSubstr(estimate.string() + ":6: expected 8 columns"));
  EXPECT_THAT(result.err, HasSubstr("found 7"));
}

TEST(EvaluateCommand, ZeroQuaternionIsRejected) {
  fs::path estimate;
  const auto result = EvaluateAgainstCircle(
      CircleWithLine(3, "1 0.5 0.5 0 0 0 0 0"), "", &estimate);
  ExpectOneLineError(result, 1);
  EXPECT_THAT(result.err, HasSubstr(estimate.string() + ":3: zero quaternion"));
}

TEST(EvaluateCommand, NonUnitQuaternionIsRejected) {
  fs::path estimate;
  const auto result = EvaluateAgainstCircle(
      CircleWithLine(3, "1 0.5 0.5 0 0 0 0 1.01"), "", &estimate);
  ExpectOneLineError(result, 1);
  EXPECT_THAT(
      result.err,
      HasSubstr(estimate.string() + ":3: quaternion norm 1.01 is not 1"));
}

TEST(EvaluateCommand, NearlyUnitQuaternionIsNormalisedSilently) {
  const auto result = EvaluateAgainstCircle(
      CircleWithLine(3, "1 0.955336 0.29552 0 0 0 0 1.0009"));
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(result.err, "");
}

TEST(EvaluateCommand, UnsortedStampsWarnAndStillEvaluate) {
  // Swap the lines of t = 3 and t = 4 (file lines 5 and 6).
  std::istringstream in(CircleLines());
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  std::swap(lines[4], lines[5]);
  std::ostringstream out;
  for (const std::string& line : lines) out << line << '\n';
  fs::path estimate;
  const auto result =
      EvaluateAgainstCircle(out.str(), "--alignment se3", &estimate);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_THAT(result.err,
              HasSubstr("warning: " + estimate.string() +
                        ":6: timestamp 3.000000 goes back in time; sorted"));
  EXPECT_THAT(result.out, HasSubstr("     pairs\t20\n"));
  EXPECT_THAT(result.out, HasSubstr("      rmse\t0.000000\n"));
}

TEST(EvaluateCommand, DuplicateStampsWarnAndKeepTheFirst) {
  // A second pose at t = 2, far away: keeping it would give a non-zero error.
  std::string text = CircleLines();
  text += "2 100 100 100 0 0 0 1\n";
  fs::path estimate;
  const auto result =
      EvaluateAgainstCircle(text, "--alignment none", &estimate);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_THAT(result.err,
              HasSubstr("warning: " + estimate.string() +
                        ":22 repeats timestamp 2.000000"));
  EXPECT_THAT(result.err, HasSubstr("keeping the first"));
  EXPECT_THAT(result.out, HasSubstr("      rmse\t0.000000\n"));
}

TEST(EvaluateCommand, FewerThanThreePairsIsAnError) {
  const auto result = EvaluateAgainstCircle(
      "0.5 0 0 0 0 0 0 1\n7 0 0 0 0 0 0 1\n100 1 0 0 0 0 0 1\n");
  ExpectOneLineError(result, 1);
  EXPECT_THAT(
      result.err,
      HasSubstr("only 1 of 3 estimate poses matched a ground-truth pose"));
  EXPECT_THAT(result.err, HasSubstr("at least 3 pairs are needed"));
}

TEST(EvaluateCommand, CollinearPositionsRefuseSim3) {
  std::ostringstream line;
  for (int i = 0; i < 10; ++i)
    line << i << " " << 0.1 * i << " " << 0.2 * i << " 0 0 0 0 1\n";
  const fs::path groundtruth = WriteFile("line.txt", line.str());
  const auto result = Evaluate("--groundtruth_path " + Quoted(groundtruth) +
                               " --estimate_path " + Quoted(groundtruth));
  ExpectOneLineError(result, 1);
  EXPECT_THAT(result.err,
              HasSubstr("degenerate (all on one line or one point)"));
  EXPECT_THAT(result.err, HasSubstr("--alignment none"));
  const auto unaligned =
      Evaluate("--groundtruth_path " + Quoted(groundtruth) +
               " --estimate_path " + Quoted(groundtruth) + " --alignment none");
  EXPECT_EQ(unaligned.exit_code, 0) << unaligned.err;
  EXPECT_THAT(unaligned.out, HasSubstr("     scale\tn/a\n"));
}

TEST(EvaluateCommand, MissingFileIsAnError) {
  const auto result =
      Evaluate("--groundtruth_path /nonexistent/gt.txt --estimate_path " +
               EvoData("fr2_desk_ORB.txt"));
  ExpectOneLineError(result, 1);
  EXPECT_THAT(result.err, HasSubstr("/nonexistent/gt.txt does not exist"));
}

TEST(EvaluateCommand, UsageErrorsExitWithTwo) {
  const std::string valid = "--groundtruth_path " +
                            EvoData("fr2_desk_groundtruth.txt") +
                            " --estimate_path " + EvoData("fr2_desk_ORB.txt");
  const auto unknown = Evaluate(valid + " --aligment se3");
  ExpectOneLineError(unknown, 2);
  EXPECT_THAT(unknown.err, HasSubstr("--aligment"));
  const auto missing =
      Evaluate("--estimate_path " + EvoData("fr2_desk_ORB.txt"));
  ExpectOneLineError(missing, 2);
  EXPECT_THAT(missing.err, HasSubstr("--groundtruth_path is required"));
  const auto malformed = Evaluate(valid + " --max_time_diff abc");
  ExpectOneLineError(malformed, 2);
  EXPECT_THAT(malformed.err, HasSubstr("--max_time_diff"));
  const auto negative = Evaluate(valid + " --max_time_diff -1");
  ExpectOneLineError(negative, 2);
  const auto choice = Evaluate(valid + " --alignment sim2");
  ExpectOneLineError(choice, 2);
  EXPECT_THAT(choice.err, HasSubstr("sim2"));
  const auto fractional = Evaluate(valid + " --rpe_delta 1.5");
  ExpectOneLineError(fractional, 1);
  EXPECT_THAT(fractional.err, HasSubstr("whole number of frames"));
}

TEST(EvaluateCommand, HelpListsEveryOptionAndTheCommandIsListed) {
  const auto help = Evaluate("-h");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* option : {"--groundtruth_path",
                             "--estimate_path",
                             "--format",
                             "--groundtruth_format",
                             "--alignment",
                             "--max_time_diff",
                             "--time_offset",
                             "--association",
                             "--rpe_delta",
                             "--rpe_unit",
                             "--output_path",
                             "--plot_path"}) {
    EXPECT_THAT(help.out, HasSubstr(option));
  }
  const auto list = testing::RunCommand(Quoted(testing::CliPath()) + " help");
  EXPECT_THAT(list.out, HasSubstr("evaluate"));
}

}  // namespace
}  // namespace vggt_slam
