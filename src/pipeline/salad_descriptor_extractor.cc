#include "vggt_slam/pipeline/salad_descriptor_extractor.h"

#include "vggt_slam/util/error.h"

namespace vggt_slam {

SaladDescriptorExtractor::SaladDescriptorExtractor(const SaladOptions& options)
    : predictor_(std::make_unique<SaladPredictor>(options)) {}

SaladDescriptorExtractor::~SaladDescriptorExtractor() = default;

std::string SaladDescriptorExtractor::Describe() const {
  return "SALAD " + predictor_->Summary();
}

int SaladDescriptorExtractor::dimension() const {
  return predictor_->dimension();
}

DescriptorMatrix SaladDescriptorExtractor::Extract(
    const std::vector<const KeyframeImage*>& frames) {
  DescriptorMatrix descriptors(frames.size(), dimension());
  if (frames.empty()) return descriptors;
  std::vector<ImageU8> images;
  images.reserve(frames.size());
  for (const KeyframeImage* frame : frames) {
    VGGT_SLAM_CHECK(frame != nullptr, "null keyframe");
    if (frame->image.empty()) {
      VGGT_SLAM_THROW_INPUT("keyframe " << frame->keyframe_index << " ("
                                        << frame->image_name
                                        << ") has no decoded image");
    }
    images.push_back(frame->image);
  }
  const SaladDescriptors rows = predictor_->Describe(images);
  for (size_t i = 0; i < rows.size(); ++i) {
    descriptors.row(i) =
        Eigen::Map<const Eigen::RowVectorXf>(rows[i].data(), rows[i].size());
  }
  return descriptors;
}

}  // namespace vggt_slam
