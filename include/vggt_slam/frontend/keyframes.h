// Keyframe selection by optical-flow disparity (METHOD.md §2).
//
// The first frame is a keyframe. On every keyframe up to `max_corners`
// Shi-Tomasi corners are detected; each later frame tracks them from the
// keyframe with pyramidal Lucas-Kanade. The frame becomes the next keyframe
// when fewer than `min_tracked_corners` corners survive, or when the mean
// displacement of the survivors exceeds `min_disparity_px` (measured on the
// image as given, i.e. the original resolution).
#pragma once

#include <memory>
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
  // Lucas-Kanade search window (square), pixels; at least 8.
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

class LucasKanadeTemplate;  // frontend's tracker (src/frontend/lucas_kanade.h)

// What later frames are tracked against: a keyframe's corners with their
// windows, gradients and structure tensors on every pyramid level, computed
// once per keyframe. Never changed once made, so that several frames can be
// tracked against it at once.
struct KeyframeReference {
  cv::Size size;
  std::shared_ptr<const LucasKanadeTemplate> tracker;
};

// Incremental selector: feed every frame of a sequence in order, either
// through Process or, to track several frames at once, through Evaluate
// (any thread) and Commit (in order).
class KeyframeSelector {
 public:
  // Throws InputError when the options fail Check().
  explicit KeyframeSelector(
      const KeyframeSelectorOptions& options = KeyframeSelectorOptions());

  // `gray`: 8-bit single-channel image. Throws InputError when it is empty,
  // of another type, or of another size than the current keyframe.
  // Commit(gray, Evaluate(reference().get(), gray)).
  KeyframeDecision Process(const cv::Mat& gray);

  // The last keyframe's reference; nullptr before the first frame.
  const std::shared_ptr<const KeyframeReference>& reference() const {
    return reference_;
  }
  // The decision for `gray` when `reference` (nullptr: none yet) is the last
  // keyframe. Every frame depends only on the last keyframe, so frames after
  // it can be evaluated concurrently: this may be called from several
  // threads at once. Throws InputError as Process does.
  KeyframeDecision Evaluate(const KeyframeReference* reference,
                            const cv::Mat& gray) const;
  // Takes the frame's decision, which must be Evaluate(reference().get(),
  // gray): counts the frame and, for a keyframe, makes it the reference.
  void Commit(const cv::Mat& gray, const KeyframeDecision& decision);

  int num_frames() const { return num_frames_; }
  int num_keyframes() const { return num_keyframes_; }

 private:
  // `frame`: the frame's index for the message, or -1.
  void CheckFrame(const KeyframeReference* reference,
                  const cv::Mat& gray,
                  int frame) const;

  KeyframeSelectorOptions options_;
  std::shared_ptr<const KeyframeReference> reference_;
  int num_frames_ = 0;
  int num_keyframes_ = 0;
};

}  // namespace vggt_slam
