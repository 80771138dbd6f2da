// SAM 3's text-prompted detector (nn/sam3.h) as the ObjectSegmenter of
// detect.h: the adapter through which `vggt-slam query --segmenter_model_path`
// segments its best keyframes.
#pragma once

#include <string>

#include "vggt_slam/nn/sam3.h"
#include "vggt_slam/pipeline/detect.h"

namespace vggt_slam {

// Every query of the detector as an instance: its mask logits on the
// detector's grid (which spans the whole, squashed, image, as detect.h
// expects), its score probability, and the image's presence probability.
// Thresholding is KeepInstances' job.
Segmentation ToSegmentation(const Sam3Detections& detections);

class Sam3ObjectSegmenter : public ObjectSegmenter {
 public:
  // Loads the detector; throws InputError as Sam3Detector does.
  explicit Sam3ObjectSegmenter(const Sam3Options& options);

  std::string Describe() const override;  // e.g. "SAM 3 (sam3, cpu, fp32)"
  Segmentation Segment(const ImageU8& image, const std::string& text) override;

 private:
  Sam3Detector detector_;
};

}  // namespace vggt_slam
