// What a reconstruct run keeps of its keyframes: no pixels, only where to
// decode them again (loop verification needs old keyframes), and which
// keyframes every regular submap holds.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/frontend/submap_predictor.h"
#include "vggt_slam/pipeline/reconstruct.h"

namespace vggt_slam {

struct KeyframeInfo {
  int input_index = -1;  // position in the run's input image list
  std::string name;
  std::filesystem::path path;
  double timestamp_s = 0.0;
  int width = 0;  // of the image file, pixels
  int height = 0;
};

class KeyframeStore {
 public:
  void Add(KeyframeInfo info) { keyframes_.push_back(std::move(info)); }
  int size() const { return static_cast<int>(keyframes_.size()); }
  bool empty() const { return keyframes_.empty(); }
  const KeyframeInfo& at(int index) const { return keyframes_.at(index); }
  const KeyframeInfo& back() const { return keyframes_.back(); }

  // The keyframe decoded from its file again. Throws InputError when the
  // file cannot be read now.
  KeyframeImage Load(int index) const;

  // Regular submaps in order, by their frames' keyframe indices.
  void AddSubmap(std::vector<int> keyframe_indices);
  // The keyframe index of frame `frame` of regular submap `submap`.
  int KeyframeOf(int submap, int frame) const;

 private:
  std::vector<KeyframeInfo> keyframes_;
  std::vector<std::vector<int>> submap_keyframes_;
};

// The decoded pixels of a keyframe handed to a network adapter. Throws
// InputError naming the keyframe when it has none.
const ImageU8& DecodedPixels(const KeyframeImage* frame);

// The network-ready copy of a prediction of `frames`, used for every submap
// and loop pair: repaired (RepairPrediction, one line per repair appended to
// `fallbacks`), with --intrinsics on each frame's grid for --camera_model
// known, and rounded as the cache stores it (ReduceForCache), so that a
// resumed run sees what the first run saw. Throws InputError when the
// predictor returned another number of frames.
void FinalizePrediction(const ReconstructOptions& options,
                        const KeyframeStore& keyframes,
                        const std::vector<const KeyframeImage*>& frames,
                        SubmapPrediction* prediction,
                        std::vector<std::string>* fallbacks);

}  // namespace vggt_slam
