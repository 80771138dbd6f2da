// Grouping keyframes into submaps (METHOD.md §3), as the authors' code and
// the simulator do: every submap has submap_size + 1 frames and submap k + 1
// starts with the last keyframe of submap k (the overlap frame); the last
// submap may be shorter but has at least 2 frames (the overlap frame and one
// new keyframe). With n keyframes the submaps start at keyframes 0,
// submap_size, 2 submap_size, ... below n - 1.
#pragma once

#include <optional>
#include <utility>
#include <vector>

#include "vggt_slam/util/error.h"

namespace vggt_slam {

// Streams keyframes (of any type) into submaps as they arrive, so that a
// submap can be predicted as soon as its last keyframe is known.
template <typename Frame>
class SubmapAssembler {
 public:
  explicit SubmapAssembler(int submap_size) : submap_size_(submap_size) {
    if (submap_size < 1) {
      VGGT_SLAM_THROW_INPUT("--submap_size must be >= 1, got " << submap_size);
    }
  }

  // Appends a keyframe. Returns the frames of the submap it completes, if
  // any; the submap's last frame stays as the next submap's overlap frame.
  std::optional<std::vector<Frame>> Add(Frame frame) {
    pending_.push_back(std::move(frame));
    if (static_cast<int>(pending_.size()) < submap_size_ + 1) {
      return std::nullopt;
    }
    return Emit();
  }

  // At the end of the input: the final, shorter submap when frames beyond
  // the overlap frame are pending.
  std::optional<std::vector<Frame>> Finish() {
    if (pending_.size() < 2) return std::nullopt;
    return Emit();
  }

  // Frames waiting for the next submap (the overlap frame first).
  const std::vector<Frame>& pending() const { return pending_; }

 private:
  std::vector<Frame> Emit() {
    std::vector<Frame> submap;
    submap.swap(pending_);
    pending_.push_back(submap.back());
    return submap;
  }

  int submap_size_;
  std::vector<Frame> pending_;
};

// The keyframe indices of every submap for `num_keyframes` keyframes.
std::vector<std::vector<int>> GroupKeyframesIntoSubmaps(int num_keyframes,
                                                        int submap_size);

}  // namespace vggt_slam
