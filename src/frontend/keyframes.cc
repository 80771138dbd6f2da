#include "vggt_slam/frontend/keyframes.h"

#include <opencv2/imgproc.hpp>
#include <sstream>

#include "lucas_kanade.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {

bool KeyframeSelectorOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(max_corners >= 1, max_corners, ">= 1");
  VGGT_SLAM_CHECK_OPTION(corner_quality > 0.0 && corner_quality < 1.0,
                         corner_quality,
                         "in (0, 1)");
  VGGT_SLAM_CHECK_OPTION(
      corner_min_distance_px >= 0.0, corner_min_distance_px, ">= 0");
  VGGT_SLAM_CHECK_OPTION(corner_block_size >= 3, corner_block_size, ">= 3");
  VGGT_SLAM_CHECK_OPTION(lk_window_px >= 8, lk_window_px, ">= 8");
  VGGT_SLAM_CHECK_OPTION(lk_max_level >= 0, lk_max_level, ">= 0");
  VGGT_SLAM_CHECK_OPTION(lk_max_iterations >= 1, lk_max_iterations, ">= 1");
  VGGT_SLAM_CHECK_OPTION(lk_epsilon > 0.0, lk_epsilon, "> 0");
  VGGT_SLAM_CHECK_OPTION(min_tracked_corners >= 1, min_tracked_corners, ">= 1");
  VGGT_SLAM_CHECK_OPTION(min_disparity_px > 0.0, min_disparity_px, "> 0");
  return true;
}

KeyframeSelector::KeyframeSelector(const KeyframeSelectorOptions& options)
    : options_(options) {
  std::string why;
  if (!options_.Check(&why)) {
    VGGT_SLAM_THROW_INPUT("keyframe selection options: " << why);
  }
}

void KeyframeSelector::CheckFrame(const KeyframeReference* reference,
                                  const cv::Mat& gray,
                                  int frame) const {
  std::ostringstream where;
  where << "keyframe selection";
  if (frame >= 0) where << ", frame " << frame;
  if (gray.empty() || gray.type() != CV_8UC1) {
    VGGT_SLAM_THROW_INPUT(where.str()
                          << ": expected a non-empty 8-bit grayscale image");
  }
  if (reference != nullptr && gray.size() != reference->size) {
    VGGT_SLAM_THROW_INPUT(
        where.str() << ": size " << gray.cols << "x" << gray.rows
                    << " differs from the keyframe's " << reference->size.width
                    << "x" << reference->size.height);
  }
}

KeyframeDecision KeyframeSelector::Process(const cv::Mat& gray) {
  CheckFrame(reference_.get(), gray, num_frames_);
  const KeyframeDecision decision = Evaluate(reference_.get(), gray);
  Commit(gray, decision);
  return decision;
}

KeyframeDecision KeyframeSelector::Evaluate(const KeyframeReference* reference,
                                            const cv::Mat& gray) const {
  CheckFrame(reference, gray, -1);
  KeyframeDecision decision;
  if (reference == nullptr) {
    decision.is_keyframe = true;
    decision.reason = "first frame";
    return decision;
  }
  const LucasKanadeTemplate& tracker = *reference->tracker;
  if (!tracker.corners().empty()) {
    std::vector<cv::Point2f> tracked;
    std::vector<uint8_t> status;
    tracker.Track(gray, &tracked, &status);
    double disparity_sum = 0.0;
    for (size_t i = 0; i < status.size(); ++i) {
      if (status[i] == 0) continue;
      ++decision.num_tracked;
      disparity_sum += cv::norm(tracked[i] - tracker.corners()[i]);
    }
    if (decision.num_tracked > 0) {
      decision.mean_disparity_px = disparity_sum / decision.num_tracked;
    }
  }
  if (decision.num_tracked < options_.min_tracked_corners) {
    decision.reason = "lost track";
  } else if (decision.mean_disparity_px > options_.min_disparity_px) {
    decision.reason = "disparity";
  } else {
    return decision;
  }
  decision.is_keyframe = true;
  return decision;
}

void KeyframeSelector::Commit(const cv::Mat& gray,
                              const KeyframeDecision& decision) {
  ++num_frames_;
  if (!decision.is_keyframe) return;
  auto reference = std::make_shared<KeyframeReference>();
  reference->size = gray.size();
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray,
                          corners,
                          options_.max_corners,
                          options_.corner_quality,
                          options_.corner_min_distance_px,
                          cv::noArray(),
                          options_.corner_block_size);
  LucasKanadeOptions lk;
  lk.window_px = options_.lk_window_px;
  lk.max_level = options_.lk_max_level;
  lk.max_iterations = options_.lk_max_iterations;
  lk.epsilon = options_.lk_epsilon;
  reference->tracker =
      std::make_shared<const LucasKanadeTemplate>(gray, corners, lk);
  reference_ = std::move(reference);
  ++num_keyframes_;
}

}  // namespace vggt_slam
