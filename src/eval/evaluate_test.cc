#include "vggt_slam/eval/evaluate.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zip.h>

#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
using testing::InputErrorOf;
namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path EvoData(const std::string& name) {
  return testing::SharedPath("data/evo_test_data/" + name);
}

// A JSON member of one of evo's saved result archives (res_files/*.zip).
nlohmann::json ReadZippedJson(const fs::path& archive, const char* member) {
  int error = 0;
  zip_t* zip = zip_open(archive.c_str(), ZIP_RDONLY, &error);
  if (zip == nullptr)
    throw std::runtime_error("cannot open " + archive.string());
  zip_stat_t stat;
  zip_stat_init(&stat);
  std::string text;
  zip_file_t* file = nullptr;
  if (zip_stat(zip, member, 0, &stat) == 0 &&
      (file = zip_fopen(zip, member, 0))) {
    text.resize(stat.size);
    const zip_int64_t read = zip_fread(file, text.data(), stat.size);
    zip_fclose(file);
    if (read != static_cast<zip_int64_t>(stat.size)) text.clear();
  }
  zip_close(zip);
  if (text.empty())
    throw std::runtime_error(archive.string() + " has no " + member);
  return nlohmann::json::parse(text);
}

// The message of the InputError that `body` throws (empty if none).
EvaluationOptions Options(
    TrajectoryAlignment alignment,
    AssociationMethod association = AssociationMethod::kEvo) {
  EvaluationOptions options;
  options.alignment = alignment;
  options.association = association;
  return options;
}

// Printed values are rounded to 6 decimals: equal within half a unit.
constexpr double kPrinted = 5e-7;

void ExpectStatisticsNear(const ErrorStatistics& actual,
                          const nlohmann::json& expected,
                          double relative_tolerance) {
  for (const auto& [name, value] : {std::pair{"rmse", actual.rmse},
                                    {"mean", actual.mean},
                                    {"median", actual.median},
                                    {"std", actual.std},
                                    {"min", actual.min},
                                    {"max", actual.max},
                                    {"sse", actual.sse}}) {
    const double reference = expected.at(name).get<double>();
    EXPECT_NEAR(value, reference, relative_tolerance * std::abs(reference))
        << name;
  }
}

// Acceptance 1, evo side: `evo_ape tum fr2_desk_groundtruth.txt
// fr2_desk_ORB.txt
// --align` as printed in evo's doc/performance.md (EXPECTED_ATE.md §1).
TEST(EvaluateFr2Desk, Se3MatchesEvoToAllPrintedDigits) {
  const EvaluationResult result =
      EvaluateTrajectoryFiles(Options(TrajectoryAlignment::kSe3),
                              EvoData("fr2_desk_groundtruth.txt"),
                              EvoData("fr2_desk_ORB.txt"));
  EXPECT_EQ(result.ate_m.count, 2174u);
  EXPECT_NEAR(result.ate_m.rmse, 0.008119, kPrinted);
  EXPECT_NEAR(result.ate_m.sse, 0.143305, kPrinted);
  EXPECT_NEAR(result.ate_m.max, 0.024300, kPrinted);
  EXPECT_NEAR(result.ate_m.mean, 0.007492, kPrinted);
  EXPECT_NEAR(result.ate_m.median, 0.007415, kPrinted);
  EXPECT_NEAR(result.ate_m.min, 0.000350, kPrinted);
  EXPECT_NEAR(result.ate_m.std, 0.003129, kPrinted);
  EXPECT_EQ(result.groundtruth_from_estimate.scale, 1.0);
  // The ground truth repeats one stamp; reading keeps the first and warns.
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_THAT(result.warnings[0],
              HasSubstr("fr2_desk_groundtruth.txt:10863 repeats timestamp"));
}

// Acceptance 1, TUM side: evaluate_ate.py --verbose (EXPECTED_ATE.md §1).
TEST(EvaluateFr2Desk, TumAssociationMatchesEvaluateAtePy) {
  const EvaluationResult result = EvaluateTrajectoryFiles(
      Options(TrajectoryAlignment::kSe3, AssociationMethod::kTum),
      EvoData("fr2_desk_groundtruth.txt"),
      EvoData("fr2_desk_ORB.txt"));
  EXPECT_EQ(result.ate_m.count, 2223u);
  EXPECT_NEAR(result.ate_m.rmse, 0.008144, kPrinted);
  EXPECT_NEAR(result.ate_m.mean, 0.007514, kPrinted);
  EXPECT_NEAR(result.ate_m.median, 0.007432, kPrinted);
  EXPECT_NEAR(result.ate_m.std, 0.003140, kPrinted);
  EXPECT_NEAR(result.ate_m.min, 0.000332, kPrinted);
  EXPECT_NEAR(result.ate_m.max, 0.024329, kPrinted);
}

// Acceptance 2: KITTI_00 against evo's own saved APE results.
TEST(EvaluateKitti00, Se3MatchesEvoSavedResults) {
  EvaluationOptions options = Options(TrajectoryAlignment::kSe3);
  options.estimate_format = TrajectoryFormat::kKitti;
  for (const auto& [estimate, archive] :
       {std::pair{"KITTI_00_ORB.txt", "orb_ape.zip"},
        {"KITTI_00_SPTAM.txt", "sptam_ape.zip"}}) {
    SCOPED_TRACE(estimate);
    const EvaluationResult result = EvaluateTrajectoryFiles(
        options, EvoData("KITTI_00_gt.txt"), EvoData(estimate));
    EXPECT_EQ(result.ate_m.count, 4541u);
    ExpectStatisticsNear(
        result.ate_m,
        ReadZippedJson(EvoData(std::string("res_files/") + archive),
                       "stats.json"),
        1e-6);
  }
  // The numbers, stated: 1.3034497 and 3.7384879.
  const EvaluationResult orb = EvaluateTrajectoryFiles(
      options, EvoData("KITTI_00_gt.txt"), EvoData("KITTI_00_ORB.txt"));
  EXPECT_NEAR(orb.ate_m.rmse, 1.3034497, 1e-6 * 1.3034497);
}

// RPE, delta 10 m, translation part, not aligned, against evo's saved results.
TEST(EvaluateKitti00, RpeByPathLengthMatchesEvoSavedResults) {
  EvaluationOptions options = Options(TrajectoryAlignment::kNone);
  options.estimate_format = TrajectoryFormat::kKitti;
  options.rpe_delta = 10.0;
  options.rpe_unit = RpeUnit::kMeters;
  for (const auto& [estimate, archive] :
       {std::pair{"KITTI_00_ORB.txt", "orb_rpe.zip"},
        {"KITTI_00_SPTAM.txt", "sptam_rpe.zip"}}) {
    SCOPED_TRACE(estimate);
    const EvaluationResult result = EvaluateTrajectoryFiles(
        options, EvoData("KITTI_00_gt.txt"), EvoData(estimate));
    ASSERT_TRUE(result.rpe.has_value());
    const fs::path path = EvoData(std::string("res_files/") + archive);
    EXPECT_THAT(
        ReadZippedJson(path, "info.json").at("title").get<std::string>(),
        HasSubstr("delta = 10.0 (m) using consecutive pairs"));
    ExpectStatisticsNear(
        result.rpe->translation_m, ReadZippedJson(path, "stats.json"), 1e-9);
    // The count that the saved sse and rmse imply.
    const nlohmann::json stats = ReadZippedJson(path, "stats.json");
    const double implied_pairs =
        stats["sse"].get<double>() / std::pow(stats["rmse"].get<double>(), 2);
    EXPECT_EQ(result.rpe->pairs.size(),
              static_cast<size_t>(std::lround(implied_pairs)));
  }
}

// Acceptance 3: EXPECTED_ATE.md §2 (pairs, SE3 rmse, Sim3 rmse, Sim3 scale,
// no-alignment rmse), printed to 6 decimals.
struct TableRow {
  const char* groundtruth;
  const char* estimate;
  size_t pairs;
  double se3_rmse;
  double sim3_rmse;
  double sim3_scale;
  double none_rmse;
};

class ExpectedAteTable : public ::testing::TestWithParam<TableRow> {};

// Stable names for CTest (the default printer shows the row's bytes).
void PrintTo(const TableRow& row, std::ostream* out) { *out << row.estimate; }

// "rgbd_dataset_freiburg1_360_rgbdslam_estimate" style test names.
std::string RowName(const ::testing::TestParamInfo<TableRow>& info) {
  const fs::path estimate(info.param.estimate);
  std::string name = estimate.parent_path().filename().string() + "_" +
                     estimate.stem().string();
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return name;
}

TEST_P(ExpectedAteTable, MatchesPairsRmseAndScale) {
  const TableRow& row = GetParam();
  const fs::path groundtruth = testing::SharedPath(row.groundtruth);
  const fs::path estimate = testing::SharedPath(row.estimate);
  for (const TrajectoryAlignment alignment : {TrajectoryAlignment::kSe3,
                                              TrajectoryAlignment::kSim3,
                                              TrajectoryAlignment::kNone}) {
    SCOPED_TRACE(TrajectoryAlignmentName(alignment));
    const EvaluationResult result =
        EvaluateTrajectoryFiles(Options(alignment), groundtruth, estimate);
    EXPECT_EQ(result.ate_m.count, row.pairs);
    const double expected =
        alignment == TrajectoryAlignment::kSe3    ? row.se3_rmse
        : alignment == TrajectoryAlignment::kSim3 ? row.sim3_rmse
                                                  : row.none_rmse;
    EXPECT_NEAR(result.ate_m.rmse, expected, kPrinted);
    EXPECT_NEAR(result.sim3_scale, row.sim3_scale, kPrinted);
  }
}

#define FR1(seq)                                                 \
  "data/tum_fr1/rgbd_dataset_freiburg1_" seq "/groundtruth.txt", \
      "data/tum_fr1/rgbd_dataset_freiburg1_" seq "/rgbdslam_estimate.txt"
INSTANTIATE_TEST_SUITE_P(
    Fr1RgbdSlam,
    ExpectedAteTable,
    ::testing::Values(
        TableRow{FR1("360"), 745, 0.070789, 0.069465, 0.936288, 0.097879},
        TableRow{FR1("desk"), 574, 0.025831, 0.025269, 1.006180, 0.046138},
        TableRow{FR1("floor"), 1189, 0.035168, 0.035166, 1.000497, 0.045976},
        TableRow{FR1("plant"), 1104, 0.061428, 0.060922, 0.989694, 0.074459},
        TableRow{FR1("rpy"), 681, 0.028749, 0.021953, 0.764608, 0.044210},
        TableRow{FR1("xyz"), 785, 0.013470, 0.013389, 1.008001, 0.020079}),
    RowName);
#undef FR1

#define EVO(gt, est) "data/evo_test_data/" gt, "data/evo_test_data/" est
INSTANTIATE_TEST_SUITE_P(
    EvoFiles,
    ExpectedAteTable,
    ::testing::Values(
        TableRow{EVO("freiburg1_xyz-groundtruth.txt",
                     "freiburg1_xyz-rgbdslam_drift.txt"),
                 785,
                 0.013470,
                 0.013389,
                 1.008001,
                 0.134185},
        TableRow{EVO("freiburg1_xyz-groundtruth.txt",
                     "freiburg1_xyz-rgbdslam_drift_short.txt"),
                 40,
                 0.008190,
                 0.006757,
                 0.965153,
                 0.132002},
        TableRow{EVO("freiburg1_xyz-groundtruth.txt",
                     "freiburg1_xyz-ORB_kf_mono.txt"),
                 32,
                 0.024302,
                 0.009755,
                 1.105622,
                 2.025142},
        TableRow{EVO("fr2_desk_groundtruth.txt", "fr2_desk_ORB.txt"),
                 2174,
                 0.008119,
                 0.006123,
                 0.996970,
                 3.173994},
        TableRow{EVO("fr2_desk_groundtruth.txt", "fr2_desk_ORB_kf_mono.txt"),
                 118,
                 0.939049,
                 0.007729,
                 2.228022,
                 2.373883}),
    RowName);
#undef EVO

// Acceptance 4: an "estimate" at the 17 fr3 frame stamps (from the rgb/ file
// names) carrying the ground-truth pose nearest in time. The first frame is
// 67 ms before the ground truth begins and must stay unmatched at 0.01 s.
TEST(EvaluateFr3Subset, FirstFrameStaysUnmatchedAtTenMilliseconds) {
  const fs::path folder =
      testing::SharedPath("data/tum_fr3_long_office_household_subset");
  const Trajectory groundtruth = ReadTumTrajectory(folder / "groundtruth.txt");
  Trajectory estimate;
  for (const auto& entry : fs::directory_iterator(folder / "rgb")) {
    estimate.timestamps_s.push_back(std::stod(entry.path().stem().string()));
  }
  std::sort(estimate.timestamps_s.begin(), estimate.timestamps_s.end());
  for (const double t : estimate.timestamps_s) {
    const auto nearest = std::min_element(
        groundtruth.timestamps_s.begin(),
        groundtruth.timestamps_s.end(),
        [t](double a, double b) { return std::abs(a - t) < std::abs(b - t); });
    estimate.world_from_cam.push_back(
        groundtruth.world_from_cam[nearest - groundtruth.timestamps_s.begin()]);
  }
  const EvaluationResult result = EvaluateTrajectories(
      Options(TrajectoryAlignment::kNone), groundtruth, estimate);
  EXPECT_EQ(result.estimate_poses, 17u);
  ASSERT_EQ(result.ate_m.count, 16u);
  EXPECT_EQ(result.association.estimate_indices.front(), 1u);
  EXPECT_EQ(result.ate_m.max,
            0.0);  // the matched poses are the ground truth's own
  EvaluationOptions wide = Options(TrajectoryAlignment::kNone);
  wide.max_time_diff_s = 0.07;
  EXPECT_EQ(EvaluateTrajectories(wide, groundtruth, estimate).ate_m.count, 17u);
}

// A helix in the ground-truth frame and a known similarity.
Trajectory Helix(size_t count) {
  Trajectory trajectory;
  for (size_t i = 0; i < count; ++i) {
    const double angle = 0.05 * static_cast<double>(i);
    trajectory.timestamps_s.push_back(100.0 + 0.5 * static_cast<double>(i));
    Rigid3d pose = Rigid3d::Identity();
    pose.linear() =
        Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.translation() = Eigen::Vector3d(
        2.0 * std::cos(angle), 2.0 * std::sin(angle), 0.1 * angle);
    trajectory.world_from_cam.push_back(pose);
  }
  return trajectory;
}

Sim3d KnownSimilarity() {
  Sim3d sim3;
  sim3.scale = 0.37;
  sim3.rotation =
      Eigen::AngleAxisd(1.2, Eigen::Vector3d(1, -2, 0.5).normalized())
          .toRotationMatrix();
  sim3.translation = Eigen::Vector3d(4.0, -1.0, 2.5);
  return sim3;
}

Trajectory Transformed(const Trajectory& trajectory, const Sim3d& sim3) {
  Trajectory result = trajectory;
  for (Rigid3d& pose : result.world_from_cam) pose = sim3.TransformPose(pose);
  return result;
}

TEST(EvaluateTrajectories, Sim3RecoversAKnownSimilarity) {
  const Trajectory groundtruth = Helix(200);
  const Sim3d estimate_from_groundtruth = KnownSimilarity();
  const Trajectory estimate =
      Transformed(groundtruth, estimate_from_groundtruth);
  EvaluationOptions options = Options(TrajectoryAlignment::kSim3);
  options.rpe_delta = 5;
  const EvaluationResult sim3 =
      EvaluateTrajectories(options, groundtruth, estimate);
  EXPECT_EQ(sim3.ate_m.count, 200u);
  EXPECT_LT(sim3.ate_m.max, 1e-9);
  EXPECT_NEAR(sim3.groundtruth_from_estimate.scale, 1.0 / 0.37, 1e-10);
  EXPECT_NEAR(sim3.sim3_scale, 1.0 / 0.37, 1e-10);
  EXPECT_TRUE(sim3.groundtruth_from_estimate.rotation.isApprox(
      estimate_from_groundtruth.rotation.transpose(), 1e-10));
  ASSERT_TRUE(sim3.rpe.has_value());
  EXPECT_EQ(sim3.rpe->pairs.size(), 39u);  // 0, 5, ..., 195
  EXPECT_LT(sim3.rpe->translation_m.max, 1e-9);
  EXPECT_LT(sim3.rpe->rotation_deg.max, 1e-6);
  // SE(3) cannot undo the scale but still reports the Sim(3) scale.
  const EvaluationResult se3 = EvaluateTrajectories(
      Options(TrajectoryAlignment::kSe3), groundtruth, estimate);
  EXPECT_GT(se3.ate_m.rmse, 0.1);
  EXPECT_EQ(se3.groundtruth_from_estimate.scale, 1.0);
  EXPECT_NEAR(se3.sim3_scale, 1.0 / 0.37, 1e-10);
}

TEST(EvaluateTrajectories, SevenScenesGroundTruthWithATumEstimate) {
  const fs::path folder = testing::SharedPath("data/sevenscenes_redkitchen");
  const Trajectory groundtruth = ReadSevenScenesPoses(folder);
  // The estimate as a TUM file with frame numbers as stamps, in another frame.
  const fs::path estimate_path = testing::MakeTempDir("seven") / "estimate.txt";
  WriteTumTrajectory(estimate_path,
                     Transformed(groundtruth, KnownSimilarity()));
  EvaluationOptions options = Options(TrajectoryAlignment::kSim3);
  options.groundtruth_format = TrajectoryFormat::kSevenScenes;
  const EvaluationResult result =
      EvaluateTrajectoryFiles(options, folder, estimate_path);
  EXPECT_EQ(result.ate_m.count, 400u);
  EXPECT_LT(result.ate_m.rmse, 1e-9);
  EXPECT_NEAR(result.sim3_scale, 1.0 / 0.37, 1e-9);
}

TEST(EvaluateTrajectories, RefusesFewerThanThreePairs) {
  const Trajectory groundtruth = Helix(50);
  Trajectory estimate = groundtruth;
  estimate.timestamps_s = {100.0, 100.5};
  estimate.world_from_cam.resize(2);
  EXPECT_THAT(
      InputErrorOf([&] {
        EvaluateTrajectories(
            Options(TrajectoryAlignment::kNone), groundtruth, estimate);
      }),
      HasSubstr("only 2 of 2 estimate poses matched a ground-truth pose"));
}

TEST(EvaluateTrajectories, RefusesSim3OnCollinearPositions) {
  Trajectory line;
  for (int i = 0; i < 10; ++i) {
    line.timestamps_s.push_back(i);
    Rigid3d pose = Rigid3d::Identity();
    pose.translation() = Eigen::Vector3d(i, 2.0 * i, -i);
    line.world_from_cam.push_back(pose);
  }
  EXPECT_THAT(InputErrorOf([&] {
                EvaluateTrajectories(
                    Options(TrajectoryAlignment::kSim3), line, line);
              }),
              HasSubstr("degenerate (all on one line"));
  const EvaluationResult none =
      EvaluateTrajectories(Options(TrajectoryAlignment::kNone), line, line);
  EXPECT_EQ(none.ate_m.rmse, 0.0);
  EXPECT_TRUE(std::isnan(none.sim3_scale));
  const nlohmann::json report = nlohmann::json::parse(
      EvaluationReportJson(none, Options(TrajectoryAlignment::kNone)));
  EXPECT_TRUE(report.at("scale").is_null());
}

TEST(EvaluateTrajectories, RefusesAnRpeDeltaWithoutPairs) {
  EvaluationOptions options = Options(TrajectoryAlignment::kSe3);
  options.rpe_delta = 1000.0;
  options.rpe_unit = RpeUnit::kMeters;
  const Trajectory helix = Helix(30);
  EXPECT_THAT(
      InputErrorOf([&] { EvaluateTrajectories(options, helix, helix); }),
      HasSubstr("rpe_delta 1000 meters gives no pose pairs"));
}

TEST(EvaluationOptions, CheckRejectsInvalidValues) {
  std::string why;
  EvaluationOptions options;
  EXPECT_TRUE(options.Check(&why));
  EXPECT_EQ(options.MaxTimeDiff(), 0.01);
  options.association = AssociationMethod::kTum;
  EXPECT_EQ(options.MaxTimeDiff(), 0.02);
  options.max_time_diff_s = -1.0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_THAT(why, HasSubstr("max_time_diff"));
  options = EvaluationOptions();
  options.rpe_delta = 1.5;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_THAT(why, HasSubstr("whole number of frames"));
  options.rpe_unit = RpeUnit::kMeters;
  EXPECT_TRUE(options.Check(&why));
  options.time_offset_s = std::nan("");
  EXPECT_FALSE(options.Check(&why));
  EXPECT_THAT(InputErrorOf([] { ParseTrajectoryAlignment("sim2"); }),
              HasSubstr("valid: sim3, se3, none"));
}

TEST(EvaluationReport, JsonHasTheDocumentedKeysWithFullPrecision) {
  EvaluationOptions options = Options(TrajectoryAlignment::kSe3);
  options.rpe_delta = 10;
  const EvaluationResult result =
      EvaluateTrajectoryFiles(options,
                              EvoData("fr2_desk_groundtruth.txt"),
                              EvoData("fr2_desk_ORB.txt"));
  const nlohmann::json report =
      nlohmann::json::parse(EvaluationReportJson(result, options));
  EXPECT_EQ(report.at("pairs").get<size_t>(), 2174u);
  EXPECT_EQ(report.at("rmse").get<double>(), result.ate_m.rmse);  // round trip
  EXPECT_EQ(report.at("sse").get<double>(), result.ate_m.sse);
  for (const char* key : {"mean", "median", "std", "min", "max", "scale"}) {
    EXPECT_TRUE(report.at(key).is_number()) << key;
  }
  EXPECT_EQ(report.at("alignment").at("method"), "se3");
  EXPECT_EQ(report.at("alignment").at("rotation").size(), 3u);
  EXPECT_EQ(report.at("rpe").at("unit"), "frames");
  EXPECT_EQ(report.at("rpe").at("pairs").get<size_t>(),
            result.rpe->pairs.size());
  EXPECT_EQ(report.at("rpe").at("translation_m").at("rmse").get<double>(),
            result.rpe->translation_m.rmse);
  EXPECT_TRUE(report.at("rpe").at("rotation_deg").at("max").is_number());
  EXPECT_EQ(report.at("options").at("max_time_diff").get<double>(), 0.01);
  EXPECT_EQ(report.at("warnings").size(), 1u);
  EvaluationResult no_rpe = result;
  no_rpe.rpe.reset();
  EXPECT_EQ(
      nlohmann::json::parse(
          EvaluationReportJson(no_rpe, Options(TrajectoryAlignment::kSe3)))
          .count("rpe"),
      0u);
}

TEST(EvaluationReport, SummaryPrintsEvoStyleRows) {
  const EvaluationResult result =
      EvaluateTrajectoryFiles(Options(TrajectoryAlignment::kSe3),
                              EvoData("fr2_desk_groundtruth.txt"),
                              EvoData("fr2_desk_ORB.txt"));
  const std::string summary =
      FormatEvaluationSummary(result, Options(TrajectoryAlignment::kSe3));
  EXPECT_THAT(summary, HasSubstr("with SE(3) Umeyama alignment"));
  EXPECT_THAT(summary, HasSubstr("     pairs\t2174\n"));
  EXPECT_THAT(summary, HasSubstr("      rmse\t0.008119\n"));
  EXPECT_THAT(summary, HasSubstr("       sse\t0.143305\n"));
  EXPECT_THAT(summary, HasSubstr("     scale\t0.996970\n"));
}

}  // namespace
}  // namespace vggt_slam
