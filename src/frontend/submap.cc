#include "vggt_slam/frontend/submap.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/statistics.h"

namespace vggt_slam {

float ConfidenceThreshold(const SubmapPrediction& submap, double percent) {
  if (!(percent >= 0.0 && percent <= 100.0)) {
    VGGT_SLAM_THROW_INPUT("confidence threshold percentile "
                          << percent << " for submap " << submap.submap_index
                          << ": must be in [0, 100]");
  }
  std::vector<float> values;
  size_t total = 0;
  for (const FramePrediction& frame : submap.frames) {
    total += static_cast<size_t>(frame.confidence.size());
  }
  values.reserve(total);
  for (size_t f = 0; f < submap.frames.size(); ++f) {
    const ImageF& confidence = submap.frames[f].confidence;
    if (!confidence.allFinite()) {
      VGGT_SLAM_THROW_INPUT("submap " << submap.submap_index << ", frame " << f
                                      << ": confidence map has non-finite "
                                         "values; expected finite confidences");
    }
    values.insert(
        values.end(), confidence.data(), confidence.data() + confidence.size());
  }
  if (values.empty()) {
    VGGT_SLAM_THROW_INPUT("submap " << submap.submap_index
                                    << ": no confidence values (no frames or "
                                       "empty confidence maps)");
  }
  const double value = NumpyPercentile(std::move(values), percent);
  return static_cast<float>(value + 1e-6);
}

Eigen::Vector3d PointInCamera(const FramePrediction& frame, int u, int v) {
  const double depth = frame.depth(v, u);
  return depth * (frame.intrinsics.inverse() * Eigen::Vector3d(u, v, 1.0));
}

}  // namespace vggt_slam
