// Keyframe selection by optical-flow disparity (METHOD.md §2).
//
// The first frame is a keyframe. On every keyframe up to `max_corners`
// Shi-Tomasi corners are detected; each later frame tracks them from the
// keyframe with pyramidal Lucas-Kanade. The frame becomes the next keyframe
// when fewer than `min_tracked_corners` corners survive, or when the mean
// displacement of the survivors exceeds `min_disparity_px` (measured on the
// image as given, i.e. the original resolution).
#pragma once

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>
#include <string>
#include <vector>

namespace vggt_slam {

struct KeyframeSelectorOptions {
  // Shi-Tomasi corners detected on each keyframe, at most.
  int max_corners = 1000;
  // Corner quality relative to the best corner's (cv::goodFeaturesToTrack).
  double corner_quality = 0.01;
  // Minimum distance between detected corners, pixels.
  double corner_min_distance_px = 8.0;
  // Neighbourhood of the corner measure, pixels.
  int corner_block_size = 7;
  // Lucas-Kanade search window (square), pixels.
  int lk_window_px = 21;
  // OpenCV maxLevel of the LK pyramid (as the authors' code passes it).
  int lk_max_level = 3;
  // LK stops after this many iterations ...
  int lk_max_iterations = 30;
  // ... or when the update is below this many pixels.
  double lk_epsilon = 0.01;
  // Fewer surviving corners than this make the frame a keyframe.
  int min_tracked_corners = 10;
  // Mean corner displacement (pixels) above which the frame is a keyframe.
  double min_disparity_px = 50.0;

  bool Check(std::string* why) const;
};

// The outcome for one frame.
struct KeyframeDecision {
  bool is_keyframe = false;
  int num_tracked = 0;             // corners that survived tracking
  double mean_disparity_px = 0.0;  // their mean displacement (0 if none)
  // "first frame", "lost track" (too few corners) or "disparity"; empty for
  // frames that are not keyframes.
  std::string reason;
};

// Incremental selector: feed every frame of a sequence in order.
class KeyframeSelector {
 public:
  // Throws InputError when the options fail Check().
  explicit KeyframeSelector(
      const KeyframeSelectorOptions& options = KeyframeSelectorOptions());

  // `gray`: 8-bit single-channel image. Throws InputError when it is empty,
  // of another type, or of another size than the current keyframe.
  KeyframeDecision Process(const cv::Mat& gray);

  int num_frames() const { return num_frames_; }
  int num_keyframes() const { return num_keyframes_; }

 private:
  void MakeKeyframe(const cv::Mat& gray);
  cv::Size LkWindow() const;

  KeyframeSelectorOptions options_;
  cv::Size keyframe_size_;
  std::vector<cv::Point2f> keyframe_corners_;
  // The keyframe's LK pyramid with derivatives (built once per keyframe).
  std::vector<cv::Mat> keyframe_pyramid_;
  // Per-frame buffers, kept to reuse their memory.
  std::vector<cv::Mat> frame_pyramid_;
  std::vector<cv::Point2f> tracked_;
  std::vector<uchar> status_;
  int num_frames_ = 0;
  int num_keyframes_ = 0;
};

}  // namespace vggt_slam
