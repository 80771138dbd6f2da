#include "vggt_slam/eval/evaluate.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {
namespace {

// evo's and TUM's default association tolerances.
constexpr double kEvoMaxTimeDiffS = 0.01;
constexpr double kTumMaxTimeDiffS = 0.02;

std::string Fixed6(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6f", value);
  return buffer;
}

// Shortest decimal that reads back exactly, for options echoed in messages.
std::string Number(double value) {
  std::array<char, 32> buffer{};
  const auto result =
      std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

std::string AlignmentTitle(TrajectoryAlignment method) {
  switch (method) {
    case TrajectoryAlignment::kSim3:
      return "with Sim(3) Umeyama alignment";
    case TrajectoryAlignment::kSe3:
      return "with SE(3) Umeyama alignment";
    case TrajectoryAlignment::kNone:
      return "not aligned";
  }
  VGGT_SLAM_CHECK(false, "unhandled alignment method");
}

Eigen::Matrix3Xd Positions(const Trajectory& trajectory,
                           const std::vector<size_t>& indices) {
  Eigen::Matrix3Xd positions(3, indices.size());
  for (size_t k = 0; k < indices.size(); ++k) {
    positions.col(k) = trajectory.world_from_cam[indices[k]].translation();
  }
  return positions;
}

constexpr const char* kAlignmentWhat =
    "alignment of the estimate onto the ground truth";

RpeResult ComputeRpe(const EvaluationOptions& options,
                     const Trajectory& groundtruth,
                     const Trajectory& estimate,
                     const EvaluationResult& result) {
  const Association& association = result.association;
  std::vector<Rigid3d> groundtruth_poses;
  std::vector<Rigid3d> estimate_poses;
  std::vector<Eigen::Vector3d> estimate_positions;
  for (size_t k = 0; k < association.size(); ++k) {
    groundtruth_poses.push_back(
        groundtruth.world_from_cam[association.groundtruth_indices[k]]);
    estimate_poses.push_back(result.groundtruth_from_estimate.TransformPose(
        estimate.world_from_cam[association.estimate_indices[k]]));
    estimate_positions.push_back(estimate_poses.back().translation());
  }
  RpeResult rpe;
  rpe.delta = *options.rpe_delta;
  rpe.unit = options.rpe_unit;
  // evo (evo_rpe, current default) picks the pairs on the estimate's poses.
  rpe.pairs =
      options.rpe_unit == RpeUnit::kFrames
          ? RpePairsByFrames(association.size(), static_cast<size_t>(rpe.delta))
          : RpePairsByPathLength(estimate_positions, rpe.delta);
  if (rpe.pairs.empty()) {
    VGGT_SLAM_THROW_INPUT(
        "rpe_delta " << Number(rpe.delta) << " " << RpeUnitName(rpe.unit)
                     << " gives no pose pairs among the " << association.size()
                     << " associated poses; use a smaller "
                        "delta");
  }
  const RelativePoseErrors errors =
      ComputeRelativePoseErrors(groundtruth_poses, estimate_poses, rpe.pairs);
  rpe.translation_m = ComputeErrorStatistics(errors.translation_m);
  rpe.rotation_deg = ComputeErrorStatistics(errors.rotation_deg);
  return rpe;
}

nlohmann::ordered_json StatisticsJson(const ErrorStatistics& stats) {
  return {{"pairs", stats.count},
          {"rmse", stats.rmse},
          {"mean", stats.mean},
          {"median", stats.median},
          {"std", stats.std},
          {"min", stats.min},
          {"max", stats.max},
          {"sse", stats.sse}};
}

// One "name<TAB>value" row per statistic, names right-aligned as evo does.
void AppendStatisticsRows(const std::vector<const ErrorStatistics*>& columns,
                          std::ostringstream& out) {
  const auto row = [&](const char* name, double ErrorStatistics::*field) {
    char label[16];
    std::snprintf(label, sizeof(label), "%10s", name);
    out << label;
    for (const ErrorStatistics* stats : columns) {
      out << '\t' << Fixed6(stats->*field);
    }
    out << '\n';
  };
  row("rmse", &ErrorStatistics::rmse);
  row("mean", &ErrorStatistics::mean);
  row("median", &ErrorStatistics::median);
  row("std", &ErrorStatistics::std);
  row("min", &ErrorStatistics::min);
  row("max", &ErrorStatistics::max);
  row("sse", &ErrorStatistics::sse);
}

}  // namespace

TrajectoryAlignment ParseTrajectoryAlignment(const std::string& name) {
  if (name == "sim3") return TrajectoryAlignment::kSim3;
  if (name == "se3") return TrajectoryAlignment::kSe3;
  if (name == "none") return TrajectoryAlignment::kNone;
  VGGT_SLAM_THROW_INPUT("unknown alignment '" << name
                                              << "'; valid: sim3, se3, none");
}

AssociationMethod ParseAssociationMethod(const std::string& name) {
  if (name == "evo") return AssociationMethod::kEvo;
  if (name == "tum") return AssociationMethod::kTum;
  VGGT_SLAM_THROW_INPUT("unknown association '" << name
                                                << "'; valid: evo, tum");
}

RpeUnit ParseRpeUnit(const std::string& name) {
  if (name == "frames") return RpeUnit::kFrames;
  if (name == "meters") return RpeUnit::kMeters;
  VGGT_SLAM_THROW_INPUT("unknown RPE unit '" << name
                                             << "'; valid: frames, meters");
}

std::string TrajectoryAlignmentName(TrajectoryAlignment method) {
  switch (method) {
    case TrajectoryAlignment::kSim3:
      return "sim3";
    case TrajectoryAlignment::kSe3:
      return "se3";
    case TrajectoryAlignment::kNone:
      return "none";
  }
  VGGT_SLAM_CHECK(false, "unhandled alignment method");
}

std::string AssociationMethodName(AssociationMethod method) {
  return method == AssociationMethod::kEvo ? "evo" : "tum";
}

std::string RpeUnitName(RpeUnit unit) {
  return unit == RpeUnit::kFrames ? "frames" : "meters";
}

TrajectoryFormat EvaluationOptions::GroundtruthFormat() const {
  return groundtruth_format.value_or(estimate_format);
}

double EvaluationOptions::MaxTimeDiff() const {
  if (max_time_diff_s) return *max_time_diff_s;
  return association == AssociationMethod::kEvo ? kEvoMaxTimeDiffS
                                                : kTumMaxTimeDiffS;
}

bool EvaluationOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !max_time_diff_s ||
          (std::isfinite(*max_time_diff_s) && *max_time_diff_s >= 0.0),
      "max_time_diff",
      Number(*max_time_diff_s),
      "a finite number >= 0 (seconds)");
  VGGT_SLAM_CHECK_OPTION_NAMED(std::isfinite(time_offset_s),
                               "time_offset",
                               Number(time_offset_s),
                               "a finite number of seconds");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !rpe_delta || (std::isfinite(*rpe_delta) && *rpe_delta > 0.0),
      "rpe_delta",
      Number(*rpe_delta),
      "a positive number");
  VGGT_SLAM_CHECK_OPTION_NAMED(!rpe_delta || rpe_unit != RpeUnit::kFrames ||
                                   std::floor(*rpe_delta) == *rpe_delta,
                               "rpe_delta",
                               Number(*rpe_delta),
                               "a whole number of frames with rpe_unit frames");
  return true;
}

EvaluationResult EvaluateTrajectories(const EvaluationOptions& options,
                                      const Trajectory& groundtruth,
                                      const Trajectory& estimate) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  EvaluationResult result;
  result.groundtruth_poses = groundtruth.size();
  result.estimate_poses = estimate.size();
  const double max_time_diff_s = options.MaxTimeDiff();
  result.association = options.association == AssociationMethod::kEvo
                           ? AssociateLikeEvo(groundtruth.timestamps_s,
                                              estimate.timestamps_s,
                                              max_time_diff_s,
                                              options.time_offset_s)
                           : AssociateLikeTum(groundtruth.timestamps_s,
                                              estimate.timestamps_s,
                                              max_time_diff_s,
                                              options.time_offset_s);
  const size_t pairs = result.association.size();
  if (pairs < kMinEvaluationPairs) {
    VGGT_SLAM_THROW_INPUT(
        "only " << pairs << " of " << estimate.size()
                << " estimate poses matched a ground-truth pose (association "
                << AssociationMethodName(options.association)
                << ", max_time_diff " << Number(max_time_diff_s)
                << " s, time_offset " << Number(options.time_offset_s)
                << " s); at least " << kMinEvaluationPairs
                << " pairs are needed. Check that both trajectories use the "
                   "same clock, or set time_offset / max_time_diff");
  }
  for (const size_t i : result.association.groundtruth_indices) {
    result.timestamps_s.push_back(groundtruth.timestamps_s[i]);
  }
  result.groundtruth_positions =
      Positions(groundtruth, result.association.groundtruth_indices);
  const Eigen::Matrix3Xd estimate_positions =
      Positions(estimate, result.association.estimate_indices);

  switch (options.alignment) {
    case TrajectoryAlignment::kSim3:
      result.groundtruth_from_estimate =
          EstimateSimilarity(estimate_positions,
                             result.groundtruth_positions,
                             true,
                             kAlignmentWhat);
      result.sim3_scale = result.groundtruth_from_estimate.scale;
      break;
    case TrajectoryAlignment::kSe3:
      result.groundtruth_from_estimate =
          EstimateSimilarity(estimate_positions,
                             result.groundtruth_positions,
                             false,
                             kAlignmentWhat);
      result.sim3_scale = EstimateSimilarity(estimate_positions,
                                             result.groundtruth_positions,
                                             true,
                                             kAlignmentWhat)
                              .scale;
      break;
    case TrajectoryAlignment::kNone:
      // The scale is informative only here; degenerate input leaves it
      // undefined.
      try {
        result.sim3_scale = EstimateSimilarity(estimate_positions,
                                               result.groundtruth_positions,
                                               true,
                                               kAlignmentWhat)
                                .scale;
      } catch (const InputError&) {
        result.sim3_scale = std::numeric_limits<double>::quiet_NaN();
      }
      break;
  }

  AbsoluteTrajectoryError ate =
      ComputeAbsoluteTrajectoryError(estimate_positions,
                                     result.groundtruth_positions,
                                     result.groundtruth_from_estimate);
  result.aligned_estimate_positions = std::move(ate.aligned_estimate_positions);
  result.ate_errors_m = std::move(ate.errors_m);
  result.ate_m = ate.stats;
  if (options.rpe_delta) {
    result.rpe = ComputeRpe(options, groundtruth, estimate, result);
  }
  return result;
}

EvaluationResult EvaluateTrajectoryFiles(
    const EvaluationOptions& options,
    const std::filesystem::path& groundtruth_path,
    const std::filesystem::path& estimate_path) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  ReadWarnings warnings;
  const Trajectory groundtruth =
      ReadTrajectory(groundtruth_path, options.GroundtruthFormat(), &warnings);
  const Trajectory estimate =
      ReadTrajectory(estimate_path, options.estimate_format, &warnings);
  EvaluationResult result =
      EvaluateTrajectories(options, groundtruth, estimate);
  result.groundtruth_path = groundtruth_path.string();
  result.estimate_path = estimate_path.string();
  result.warnings = std::move(warnings);
  return result;
}

std::string FormatEvaluationSummary(const EvaluationResult& result,
                                    const EvaluationOptions& options) {
  std::ostringstream out;
  out << "APE w.r.t. translation part (m)\n("
      << AlignmentTitle(options.alignment) << "; association "
      << AssociationMethodName(options.association) << ", max_time_diff "
      << Number(options.MaxTimeDiff()) << " s, time_offset "
      << Number(options.time_offset_s) << " s; " << result.association.size()
      << " of " << result.estimate_poses << " estimate poses matched)\n\n";
  char label[32];
  std::snprintf(
      label, sizeof(label), "%10s\t%zu\n", "pairs", result.ate_m.count);
  out << label;
  AppendStatisticsRows({&result.ate_m}, out);
  std::snprintf(label, sizeof(label), "%10s\t", "scale");
  out << label
      << (std::isnan(result.sim3_scale) ? std::string("n/a")
                                        : Fixed6(result.sim3_scale))
      << '\n';
  if (result.rpe) {
    const RpeResult& rpe = *result.rpe;
    out << "\nRPE for delta = " << Number(rpe.delta) << " ("
        << RpeUnitName(rpe.unit) << ") using consecutive pairs, "
        << rpe.pairs.size() << " pairs\n"
        << "          \ttrans (m)\trot (deg)\n";
    AppendStatisticsRows({&rpe.translation_m, &rpe.rotation_deg}, out);
  }
  return out.str();
}

std::string EvaluationReportJson(const EvaluationResult& result,
                                 const EvaluationOptions& options) {
  const ErrorStatistics& ate = result.ate_m;
  const Sim3d& sim3 = result.groundtruth_from_estimate;
  nlohmann::ordered_json report = {
      {"pairs", ate.count},
      {"rmse", ate.rmse},
      {"mean", ate.mean},
      {"median", ate.median},
      {"std", ate.std},
      {"min", ate.min},
      {"max", ate.max},
      {"sse", ate.sse},
      // nlohmann writes NaN as null: the scale is undefined then.
      {"scale", result.sim3_scale},
      {"alignment",
       {{"method", TrajectoryAlignmentName(options.alignment)},
        {"scale", sim3.scale},
        {"rotation",
         {{sim3.rotation(0, 0), sim3.rotation(0, 1), sim3.rotation(0, 2)},
          {sim3.rotation(1, 0), sim3.rotation(1, 1), sim3.rotation(1, 2)},
          {sim3.rotation(2, 0), sim3.rotation(2, 1), sim3.rotation(2, 2)}}},
        {"translation",
         {sim3.translation.x(), sim3.translation.y(), sim3.translation.z()}}}},
      {"groundtruth_poses", result.groundtruth_poses},
      {"estimate_poses", result.estimate_poses},
      {"inputs",
       {{"groundtruth_path", result.groundtruth_path},
        {"estimate_path", result.estimate_path}}},
      {"options",
       {{"format", TrajectoryFormatName(options.estimate_format)},
        {"groundtruth_format",
         TrajectoryFormatName(options.GroundtruthFormat())},
        {"alignment", TrajectoryAlignmentName(options.alignment)},
        {"association", AssociationMethodName(options.association)},
        {"max_time_diff", options.MaxTimeDiff()},
        {"time_offset", options.time_offset_s}}},
      {"warnings", result.warnings}};
  if (options.rpe_delta) {
    report["options"]["rpe_delta"] = *options.rpe_delta;
    report["options"]["rpe_unit"] = RpeUnitName(options.rpe_unit);
  }
  if (result.rpe) {
    const RpeResult& rpe = *result.rpe;
    report["rpe"] = {{"delta", rpe.delta},
                     {"unit", RpeUnitName(rpe.unit)},
                     {"pairs", rpe.pairs.size()},
                     {"translation_m", StatisticsJson(rpe.translation_m)},
                     {"rotation_deg", StatisticsJson(rpe.rotation_deg)}};
  }
  return report.dump(2) + "\n";
}

void WriteEvaluationReport(const std::filesystem::path& path,
                           const EvaluationResult& result,
                           const EvaluationOptions& options) {
  const std::string text = EvaluationReportJson(result, options);
  WriteFileAtomically(path, [&](std::ostream& out) { out << text; });
}

}  // namespace vggt_slam
