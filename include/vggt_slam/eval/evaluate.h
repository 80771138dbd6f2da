// Trajectory evaluation with evo's numbers: association, Umeyama alignment of
// the estimate onto the ground truth, absolute trajectory error (APE on the
// translation part, "ATE") and optionally the relative pose error (RPE).
// This is what `vggt-slam evaluate` runs; see docs/cli.md.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "vggt_slam/eval/association.h"
#include "vggt_slam/eval/metrics.h"
#include "vggt_slam/geometry/rigid.h"
#include "vggt_slam/io/trajectory.h"

namespace vggt_slam {

enum class TrajectoryAlignment { kSim3, kSe3, kNone };
enum class AssociationMethod { kEvo, kTum };
enum class RpeUnit { kFrames, kMeters };

// Name parsers (throw InputError listing the valid names) and their inverses.
TrajectoryAlignment ParseTrajectoryAlignment(const std::string& name);
AssociationMethod ParseAssociationMethod(const std::string& name);
RpeUnit ParseRpeUnit(const std::string& name);
std::string TrajectoryAlignmentName(TrajectoryAlignment method);
std::string AssociationMethodName(AssociationMethod method);
std::string RpeUnitName(RpeUnit unit);

// Associated pose pairs below this count are refused (alignment needs 3).
constexpr size_t kMinEvaluationPairs = 3;

struct EvaluationOptions {
  // File layout of the estimate (and of the ground truth unless set below).
  TrajectoryFormat estimate_format = TrajectoryFormat::kTum;
  // File layout of the ground truth when it differs from the estimate's.
  std::optional<TrajectoryFormat> groundtruth_format;
  // Umeyama alignment of the estimate onto the ground truth (VGGT-SLAM's
  // evaluation uses Sim(3), evo's -as).
  TrajectoryAlignment alignment = TrajectoryAlignment::kSim3;
  // Timestamp association rule: evo's (default) or TUM's associate.py.
  AssociationMethod association = AssociationMethod::kEvo;
  // Largest accepted |dt| in seconds; unset: 0.01 for evo, 0.02 for tum.
  std::optional<double> max_time_diff_s;
  // Added to every estimate stamp before association, seconds.
  double time_offset_s = 0.0;
  // RPE step; the RPE is computed only when this is set.
  std::optional<double> rpe_delta;
  // Unit of rpe_delta: frames (an integer >= 1) or metres of travelled path.
  RpeUnit rpe_unit = RpeUnit::kFrames;

  TrajectoryFormat GroundtruthFormat() const;
  // max_time_diff_s or the association method's default.
  double MaxTimeDiff() const;
  bool Check(std::string* why) const;
};

struct RpeResult {
  double delta = 0.0;
  RpeUnit unit = RpeUnit::kFrames;
  IndexPairs pairs;  // into the associated sequence
  ErrorStatistics translation_m;
  ErrorStatistics rotation_deg;
};

struct EvaluationResult {
  std::string groundtruth_path;  // as given (empty for in-memory input)
  std::string estimate_path;
  size_t groundtruth_poses = 0;  // read from the files
  size_t estimate_poses = 0;
  Association association;
  // Applied alignment, mapping estimate world coordinates onto the ground
  // truth's (identity for TrajectoryAlignment::kNone).
  Sim3d groundtruth_from_estimate;
  // The Sim(3) Umeyama scale estimate -> ground truth whatever alignment was
  // applied (NaN when the positions are degenerate and alignment is none).
  double sim3_scale = 1.0;
  // Per associated pair: the ground-truth stamp, ground-truth and aligned
  // estimate positions (3 x N) and their distance, the APE on the
  // translation part.
  std::vector<double> timestamps_s;
  Eigen::Matrix3Xd groundtruth_positions;
  Eigen::Matrix3Xd aligned_estimate_positions;
  std::vector<double> ate_errors_m;
  ErrorStatistics ate_m;
  std::optional<RpeResult> rpe;       // when options.rpe_delta is set
  std::vector<std::string> warnings;  // from reading the files
};

// Evaluates `estimate` against `groundtruth` (stamps sorted, as the readers
// return them). Throws InputError for invalid options, fewer than
// kMinEvaluationPairs associated pairs, degenerate positions (collinear or a
// single point) under sim3/se3 alignment, or an RPE delta without pairs.
EvaluationResult EvaluateTrajectories(const EvaluationOptions& options,
                                      const Trajectory& groundtruth,
                                      const Trajectory& estimate);

// Reads both files in the formats of `options`, then EvaluateTrajectories;
// reading warnings are returned in the result, not logged.
EvaluationResult EvaluateTrajectoryFiles(
    const EvaluationOptions& options,
    const std::filesystem::path& groundtruth_path,
    const std::filesystem::path& estimate_path);

// The human-readable summary `vggt-slam evaluate` prints: one statistic per
// line with 6 decimals, as evo's table (pairs, rmse, mean, median, std, min,
// max, sse, scale), then the RPE table when present.
std::string FormatEvaluationSummary(const EvaluationResult& result,
                                    const EvaluationOptions& options);

// JSON report with top-level keys pairs, rmse, mean, median, std, min, max,
// sse, scale (the Sim(3) scale, null when undefined), alignment {method,
// scale, rotation, translation}, rpe {...} when computed, plus options,
// inputs and warnings. Doubles are written with full precision.
std::string EvaluationReportJson(const EvaluationResult& result,
                                 const EvaluationOptions& options);
void WriteEvaluationReport(const std::filesystem::path& path,
                           const EvaluationResult& result,
                           const EvaluationOptions& options);

}  // namespace vggt_slam
