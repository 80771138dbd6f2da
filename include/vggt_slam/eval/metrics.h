// Trajectory error metrics with evo's definitions (evo.core.metrics).
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

#include "vggt_slam/geometry/rigid.h"

namespace vggt_slam {

// Summary of a list of errors, as evo reports it: population std (numpy's
// default), median of an even count = mean of the two middle values.
struct ErrorStatistics {
  size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double std = 0.0;
  double min = 0.0;
  double max = 0.0;
  double sse = 0.0;  // sum of squared errors
};

// Throws InternalError when `errors` is empty.
ErrorStatistics ComputeErrorStatistics(const std::vector<double>& errors);

// Absolute trajectory error (evo's APE on the translation part) of positions
// associated pair by pair (column k of both is the same instant), after
// mapping the estimate by `groundtruth_from_estimate`: the one ATE of the
// project (`vggt-slam evaluate` and `vggt-slam simulate` both use it).
struct AbsoluteTrajectoryError {
  Eigen::Matrix3Xd aligned_estimate_positions;  // 3 x N, ground-truth frame
  std::vector<double> errors_m;                 // per pair, metres
  ErrorStatistics stats;                        // of errors_m
};
// Throws InternalError when the two sets differ in size or are empty.
AbsoluteTrajectoryError ComputeAbsoluteTrajectoryError(
    const Eigen::Matrix3Xd& estimate_positions,
    const Eigen::Matrix3Xd& groundtruth_positions,
    const Sim3d& groundtruth_from_estimate);

using IndexPairs = std::vector<std::pair<size_t, size_t>>;

// evo's consecutive pairs for a frame delta: indices 0, delta, 2 delta, ...
// below `count`, each paired with the next one. delta >= 1.
IndexPairs RpePairsByFrames(size_t count, size_t delta);

// evo's consecutive pairs for a path-length delta (filter_pairs_by_path): walk
// along the positions accumulating the travelled distance; every index at
// which it reaches delta_m is kept and the sum restarts from 0 there. Kept
// indices are paired with the next kept one. The first kept index is the first
// pose at delta_m of path from pose 0, not pose 0 itself.
IndexPairs RpePairsByPathLength(const std::vector<Eigen::Vector3d>& positions,
                                double delta_m);

// Relative pose errors of pairs (i, j): E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) with
// Q the ground truth and P the estimate (world_from_cam); translation part
// |t(E)| in metres and rotation angle of R(E) in degrees. Inverses use the
// transpose of the stored 3x3 block, as evo does.
struct RelativePoseErrors {
  std::vector<double> translation_m;
  std::vector<double> rotation_deg;
};
RelativePoseErrors ComputeRelativePoseErrors(
    const std::vector<Rigid3d>& groundtruth_world_from_cam,
    const std::vector<Rigid3d>& estimate_world_from_cam,
    const IndexPairs& pairs);

}  // namespace vggt_slam
