#include "vggt_slam/frontend/keyframes.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <sstream>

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
  VGGT_SLAM_CHECK_OPTION(lk_window_px >= 3, lk_window_px, ">= 3");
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

void KeyframeSelector::MakeKeyframe(const cv::Mat& gray) {
  keyframe_size_ = gray.size();
  keyframe_corners_.clear();
  cv::goodFeaturesToTrack(gray,
                          keyframe_corners_,
                          options_.max_corners,
                          options_.corner_quality,
                          options_.corner_min_distance_px,
                          cv::noArray(),
                          options_.corner_block_size);
  // Every later frame tracks from this keyframe: building its pyramid and
  // Scharr derivatives once gives calcOpticalFlowPyrLK what it would
  // otherwise rebuild from the image on every call (the same values: its
  // own internal pyramid uses these borders). Copied, not a view of `gray`.
  cv::buildOpticalFlowPyramid(gray,
                              keyframe_pyramid_,
                              LkWindow(),
                              options_.lk_max_level,
                              /*withDerivatives=*/true,
                              cv::BORDER_REFLECT_101,
                              cv::BORDER_CONSTANT,
                              /*tryReuseInputImage=*/false);
  ++num_keyframes_;
}

cv::Size KeyframeSelector::LkWindow() const {
  return cv::Size(options_.lk_window_px, options_.lk_window_px);
}

KeyframeDecision KeyframeSelector::Process(const cv::Mat& gray) {
  const int frame = num_frames_;
  if (gray.empty() || gray.type() != CV_8UC1) {
    VGGT_SLAM_THROW_INPUT("keyframe selection, frame "
                          << frame
                          << ": expected a non-empty 8-bit grayscale image");
  }
  ++num_frames_;
  KeyframeDecision decision;
  if (keyframe_pyramid_.empty()) {
    MakeKeyframe(gray);
    decision.is_keyframe = true;
    decision.reason = "first frame";
    return decision;
  }
  if (gray.size() != keyframe_size_) {
    VGGT_SLAM_THROW_INPUT("keyframe selection, frame "
                          << frame << ": size " << gray.cols << "x" << gray.rows
                          << " differs from the keyframe's "
                          << keyframe_size_.width << "x"
                          << keyframe_size_.height);
  }
  if (!keyframe_corners_.empty()) {
    // The buffers are members so that their memory is reused frame after
    // frame; the frame's pyramid may view `gray` (used only in this call).
    cv::buildOpticalFlowPyramid(
        gray, frame_pyramid_, LkWindow(), options_.lk_max_level, false);
    cv::calcOpticalFlowPyrLK(
        keyframe_pyramid_,
        frame_pyramid_,
        keyframe_corners_,
        tracked_,
        status_,
        // The tracking error is not used; asking for none skips a pass over
        // every window at level 0 (statuses and tracks are the same).
        cv::noArray(),
        LkWindow(),
        options_.lk_max_level,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                         options_.lk_max_iterations,
                         options_.lk_epsilon));
    double disparity_sum = 0.0;
    for (size_t i = 0; i < status_.size(); ++i) {
      if (status_[i] == 0) continue;
      ++decision.num_tracked;
      disparity_sum += cv::norm(tracked_[i] - keyframe_corners_[i]);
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
  MakeKeyframe(gray);
  return decision;
}

}  // namespace vggt_slam
