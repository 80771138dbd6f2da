#include "vggt_slam/frontend/submap.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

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
  const double value = PercentileInPlace(&values, percent);
  return static_cast<float>(value + 1e-6);
}

Eigen::Vector3d PointInCamera(const FramePrediction& frame, int u, int v) {
  const double depth = frame.depth(v, u);
  return depth * (frame.intrinsics.inverse() * Eigen::Vector3d(u, v, 1.0));
}

void RepairPrediction(SubmapPrediction* submap,
                      std::vector<std::string>* fallbacks) {
  int bad_pixels = 0;
  std::vector<int> bad_focal;
  std::vector<int> bad_pose;
  for (size_t f = 0; f < submap->frames.size(); ++f) {
    FramePrediction& frame = submap->frames[f];
    VGGT_SLAM_CHECK(frame.depth.rows() == frame.confidence.rows() &&
                        frame.depth.cols() == frame.confidence.cols() &&
                        frame.depth.size() > 0,
                    "frame " << f << " has mismatched or empty maps");
    for (Eigen::Index i = 0; i < frame.depth.size(); ++i) {
      float& depth = frame.depth.data()[i];
      float& confidence = frame.confidence.data()[i];
      if (!std::isfinite(depth) || !std::isfinite(confidence)) {
        depth = 0.0f;
        confidence = 0.0f;
        ++bad_pixels;
      }
    }
    Eigen::Matrix3d& k = frame.intrinsics;
    for (int axis = 0; axis < 2; ++axis) {
      if (!std::isfinite(k(axis, axis)) || !(k(axis, axis) > 0.0) ||
          !k.allFinite()) {
        bad_focal.push_back(static_cast<int>(f));
        k = Eigen::Matrix3d::Identity();
        k(0, 0) = k(1, 1) = frame.width();
        k(0, 2) = frame.width() / 2.0;
        k(1, 2) = frame.height() / 2.0;
        break;
      }
    }
    if (!frame.cam_from_world.matrix().allFinite()) {
      bad_pose.push_back(static_cast<int>(f));
      frame.cam_from_world =
          f == 0 ? Rigid3d::Identity() : submap->frames[f - 1].cam_from_world;
    }
  }
  const auto frame_list = [](const std::vector<int>& frames) {
    std::string text;
    for (int f : frames) text += (text.empty() ? "" : ",") + std::to_string(f);
    return text;
  };
  if (bad_pixels > 0) {
    fallbacks->push_back(std::to_string(bad_pixels) +
                         " pixels with non-finite depth or confidence set to "
                         "depth 0, confidence 0 (unused)");
  }
  if (!bad_focal.empty()) {
    fallbacks->push_back("non-finite or non-positive focal length in frames " +
                         frame_list(bad_focal) + " replaced by the grid width");
  }
  if (!bad_pose.empty()) {
    fallbacks->push_back("non-finite pose in frames " + frame_list(bad_pose) +
                         " replaced by the previous frame's");
  }
}

}  // namespace vggt_slam
