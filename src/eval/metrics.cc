#include "vggt_slam/eval/metrics.h"

#include <algorithm>
#include <cmath>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/statistics.h"

namespace vggt_slam {

ErrorStatistics ComputeErrorStatistics(const std::vector<double>& errors) {
  VGGT_SLAM_CHECK(!errors.empty(), "no errors to summarise");
  ErrorStatistics stats;
  stats.count = errors.size();
  const double n = static_cast<double>(errors.size());
  double sum = 0.0;
  for (const double e : errors) {
    sum += e;
    stats.sse += e * e;
  }
  stats.mean = sum / n;
  stats.rmse = std::sqrt(stats.sse / n);
  double squared_deviations = 0.0;
  for (const double e : errors) {
    squared_deviations += (e - stats.mean) * (e - stats.mean);
  }
  stats.std = std::sqrt(squared_deviations / n);
  const auto [min, max] = std::minmax_element(errors.begin(), errors.end());
  stats.min = *min;
  stats.max = *max;
  stats.median = Median(errors);
  return stats;
}

AbsoluteTrajectoryError ComputeAbsoluteTrajectoryError(
    const Eigen::Matrix3Xd& estimate_positions,
    const Eigen::Matrix3Xd& groundtruth_positions,
    const Sim3d& groundtruth_from_estimate) {
  VGGT_SLAM_CHECK(estimate_positions.cols() == groundtruth_positions.cols(),
                  estimate_positions.cols()
                      << " estimate positions for "
                      << groundtruth_positions.cols() << " ground-truth ones");
  const Sim3d& sim3 = groundtruth_from_estimate;
  AbsoluteTrajectoryError ate;
  ate.aligned_estimate_positions =
      ((sim3.scale * sim3.rotation) * estimate_positions).colwise() +
      sim3.translation;
  const Eigen::Index pairs = estimate_positions.cols();
  ate.errors_m.resize(static_cast<size_t>(pairs));
  for (Eigen::Index k = 0; k < pairs; ++k) {
    ate.errors_m[k] =
        (ate.aligned_estimate_positions.col(k) - groundtruth_positions.col(k))
            .norm();
  }
  ate.stats = ComputeErrorStatistics(ate.errors_m);
  return ate;
}

IndexPairs RpePairsByFrames(size_t count, size_t delta) {
  VGGT_SLAM_CHECK(delta >= 1, "frame delta must be at least 1");
  IndexPairs pairs;
  for (size_t i = 0; i + delta < count; i += delta)
    pairs.emplace_back(i, i + delta);
  return pairs;
}

IndexPairs RpePairsByPathLength(const std::vector<Eigen::Vector3d>& positions,
                                double delta_m) {
  std::vector<size_t> kept;
  double path_m = 0.0;
  for (size_t i = 1; i < positions.size(); ++i) {
    path_m += (positions[i] - positions[i - 1]).norm();
    if (path_m >= delta_m) {
      kept.push_back(i);
      path_m = 0.0;
    }
  }
  IndexPairs pairs;
  for (size_t k = 1; k < kept.size(); ++k)
    pairs.emplace_back(kept[k - 1], kept[k]);
  return pairs;
}

RelativePoseErrors ComputeRelativePoseErrors(
    const std::vector<Rigid3d>& groundtruth_world_from_cam,
    const std::vector<Rigid3d>& estimate_world_from_cam,
    const IndexPairs& pairs) {
  VGGT_SLAM_CHECK(
      groundtruth_world_from_cam.size() == estimate_world_from_cam.size(),
      "RPE needs paired poses");
  RelativePoseErrors errors;
  errors.translation_m.reserve(pairs.size());
  errors.rotation_deg.reserve(pairs.size());
  for (const auto& [i, j] : pairs) {
    const Rigid3d groundtruth_j_from_i =
        groundtruth_world_from_cam[i].inverse(Eigen::Isometry) *
        groundtruth_world_from_cam[j];
    const Rigid3d estimate_j_from_i =
        estimate_world_from_cam[i].inverse(Eigen::Isometry) *
        estimate_world_from_cam[j];
    const Rigid3d error =
        groundtruth_j_from_i.inverse(Eigen::Isometry) * estimate_j_from_i;
    errors.translation_m.push_back(error.translation().norm());
    // Through a quaternion as scipy's Rotation does; robust near 0 and 180 deg.
    const Eigen::AngleAxisd angle_axis(
        Eigen::Quaterniond(Eigen::Matrix3d(error.linear())).normalized());
    errors.rotation_deg.push_back(std::abs(angle_axis.angle()) * 180.0 / M_PI);
  }
  return errors;
}

}  // namespace vggt_slam
