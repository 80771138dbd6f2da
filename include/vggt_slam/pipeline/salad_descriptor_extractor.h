// SALAD (nn/salad.h) behind the pipeline's DescriptorExtractor interface
// (submap_predictor.h): one 8448-d, L2-normalised descriptor per keyframe for
// the retrieval database (METHOD.md §5).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/frontend/submap_predictor.h"
#include "vggt_slam/nn/salad.h"

namespace vggt_slam {

// Which picture of a keyframe SALAD describes.
enum class SaladInput {
  // The VGGT-preprocessed frame (nn/preprocess.h crop mode: 518 wide,
  // centre-cropped to 518 rows), as the released VGGT-SLAM does (METHOD.md
  // §5); portrait and odd-aspect images lose their top and bottom.
  kVggtCrop,
  kOriginal,  // the decoded image as stored
};
// "vggt_crop" | "original"; throws InputError naming --salad_input otherwise.
SaladInput ParseSaladInput(const std::string& name);
const char* SaladInputName(SaladInput input);

class SaladDescriptorExtractor : public DescriptorExtractor {
 public:
  // Loads the network (SaladPredictor). Throws InputError for bad weights,
  // config or device.
  explicit SaladDescriptorExtractor(const SaladOptions& options,
                                    SaladInput input = SaladInput::kVggtCrop);
  ~SaladDescriptorExtractor() override;

  // e.g. "SALAD salad-dinov2-b14, cpu, fp32".
  std::string Describe() const override;
  int dimension() const override;
  DescriptorMatrix Extract(
      const std::vector<const KeyframeImage*>& frames) override;

 private:
  std::unique_ptr<SaladPredictor> predictor_;
  SaladInput input_;
};

}  // namespace vggt_slam
