#include "vggt_slam/frontend/keyframes.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <sstream>

#include "vggt_slam/util/error.h"

namespace vggt_slam {

bool KeyframeSelectorOptions::Check(std::string* why) const {
  std::ostringstream problem;
  if (max_corners < 1)
    problem << "max_corners must be >= 1";
  else if (!(corner_quality > 0.0 && corner_quality < 1.0))
    problem << "corner_quality must be in (0, 1)";
  else if (!(corner_min_distance_px >= 0.0))
    problem << "corner_min_distance_px must be >= 0";
  else if (corner_block_size < 3)
    problem << "corner_block_size must be >= 3";
  else if (lk_window_px < 3)
    problem << "lk_window_px must be >= 3";
  else if (lk_max_level < 0)
    problem << "lk_max_level must be >= 0";
  else if (lk_max_iterations < 1)
    problem << "lk_max_iterations must be >= 1";
  else if (!(lk_epsilon > 0.0))
    problem << "lk_epsilon must be > 0";
  else if (min_tracked_corners < 1)
    problem << "min_tracked_corners must be >= 1";
  else if (!(min_disparity_px > 0.0))
    problem << "min_disparity_px must be > 0";
  if (why != nullptr) *why = problem.str();
  return problem.str().empty();
}

KeyframeSelector::KeyframeSelector(const KeyframeSelectorOptions& options)
    : options_(options) {
  std::string why;
  if (!options_.Check(&why)) {
    VGGT_SLAM_THROW_INPUT("keyframe selection options: " << why);
  }
}

void KeyframeSelector::MakeKeyframe(const cv::Mat& gray) {
  keyframe_gray_ = gray.clone();
  keyframe_corners_.clear();
  cv::goodFeaturesToTrack(keyframe_gray_,
                          keyframe_corners_,
                          options_.max_corners,
                          options_.corner_quality,
                          options_.corner_min_distance_px,
                          cv::noArray(),
                          options_.corner_block_size);
  ++num_keyframes_;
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
  if (keyframe_gray_.empty()) {
    MakeKeyframe(gray);
    decision.is_keyframe = true;
    decision.reason = "first frame";
    return decision;
  }
  if (gray.size() != keyframe_gray_.size()) {
    VGGT_SLAM_THROW_INPUT("keyframe selection, frame "
                          << frame << ": size " << gray.cols << "x" << gray.rows
                          << " differs from the keyframe's "
                          << keyframe_gray_.cols << "x" << keyframe_gray_.rows);
  }
  if (!keyframe_corners_.empty()) {
    std::vector<cv::Point2f> tracked;
    std::vector<uchar> status;
    std::vector<float> error;
    cv::calcOpticalFlowPyrLK(
        keyframe_gray_,
        gray,
        keyframe_corners_,
        tracked,
        status,
        error,
        cv::Size(options_.lk_window_px, options_.lk_window_px),
        options_.lk_max_level,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                         options_.lk_max_iterations,
                         options_.lk_epsilon));
    double disparity_sum = 0.0;
    for (size_t i = 0; i < status.size(); ++i) {
      if (status[i] == 0) continue;
      ++decision.num_tracked;
      disparity_sum += cv::norm(tracked[i] - keyframe_corners_[i]);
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
