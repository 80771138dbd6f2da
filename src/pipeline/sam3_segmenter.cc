#include "vggt_slam/pipeline/sam3_segmenter.h"

#include <cstring>

#include "vggt_slam/util/error.h"

namespace vggt_slam {

Segmentation ToSegmentation(const Sam3Detections& detections) {
  const size_t grid = static_cast<size_t>(detections.mask_height) *
                      static_cast<size_t>(detections.mask_width);
  VGGT_SLAM_CHECK(
      detections.mask_logits.size() == grid * detections.num_instances &&
          detections.scores.size() ==
              static_cast<size_t>(detections.num_instances),
      "SAM 3 gave " << detections.mask_logits.size() << " mask logits and "
                    << detections.scores.size() << " scores for "
                    << detections.num_instances << " instances");
  Segmentation segmentation;
  segmentation.presence = detections.presence;
  segmentation.instances.resize(detections.num_instances);
  for (int i = 0; i < detections.num_instances; ++i) {
    SegmentedInstance& instance = segmentation.instances[i];
    instance.score = detections.scores[i];
    instance.mask_logits.resize(detections.mask_height, detections.mask_width);
    std::memcpy(instance.mask_logits.data(),
                detections.mask_logits.data() + grid * i,
                grid * sizeof(float));
  }
  return segmentation;
}

Sam3ObjectSegmenter::Sam3ObjectSegmenter(const Sam3Options& options)
    : detector_(options) {}

std::string Sam3ObjectSegmenter::Describe() const {
  return "SAM 3 (" + detector_.Summary() + ")";
}

Segmentation Sam3ObjectSegmenter::Segment(const ImageU8& image,
                                          const std::string& text) {
  return ToSegmentation(detector_.Detect(image, text));
}

}  // namespace vggt_slam
