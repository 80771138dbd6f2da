#include "keyframe_store.h"

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/network_grid.h"
#include "vggt_slam/pipeline/cache.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {

KeyframeImage KeyframeStore::Load(int index) const {
  const KeyframeInfo& info = at(index);
  KeyframeImage keyframe;
  keyframe.keyframe_index = index;
  keyframe.input_index = info.input_index;
  keyframe.image_name = info.name;
  keyframe.path = info.path;
  keyframe.timestamp_s = info.timestamp_s;
  keyframe.image = ReadImage(info.path);
  return keyframe;
}

const ImageU8& DecodedPixels(const KeyframeImage* frame) {
  VGGT_SLAM_CHECK(frame != nullptr, "null keyframe");
  if (frame->image.empty()) {
    VGGT_SLAM_THROW_INPUT("keyframe " << frame->keyframe_index << " ("
                                      << frame->image_name
                                      << ") has no decoded image");
  }
  return frame->image;
}

void KeyframeStore::AddSubmap(std::vector<int> keyframe_indices) {
  submap_keyframes_.push_back(std::move(keyframe_indices));
}

int KeyframeStore::KeyframeOf(int submap, int frame) const {
  return submap_keyframes_.at(submap).at(frame);
}

void FinalizePrediction(const ReconstructOptions& options,
                        const KeyframeStore& keyframes,
                        const std::vector<const KeyframeImage*>& frames,
                        SubmapPrediction* prediction,
                        std::vector<std::string>* fallbacks) {
  if (prediction->frames.size() != frames.size()) {
    VGGT_SLAM_THROW_INPUT("predictor returned " << prediction->frames.size()
                                                << " frames for "
                                                << frames.size());
  }
  RepairPrediction(prediction, fallbacks);
  if (options.camera_model == CameraModel::kKnown) {
    for (size_t f = 0; f < frames.size(); ++f) {
      FramePrediction& frame = prediction->frames[f];
      const KeyframeInfo& info = keyframes.at(frames[f]->keyframe_index);
      frame.intrinsics = KnownIntrinsicsOnGrid(options.intrinsics,
                                               info.width,
                                               info.height,
                                               frame.width(),
                                               frame.height());
    }
  }
  ReduceForCache(prediction);
}

}  // namespace vggt_slam
