#include "vggt_slam/pipeline/salad_descriptor_extractor.h"

#include "keyframe_store.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {

SaladInput ParseSaladInput(const std::string& name) {
  if (name == "vggt_crop") return SaladInput::kVggtCrop;
  if (name == "original") return SaladInput::kOriginal;
  VGGT_SLAM_THROW_INPUT("--salad_input: unknown value '"
                        << name << "'; valid: vggt_crop, original");
}

const char* SaladInputName(SaladInput input) {
  return input == SaladInput::kVggtCrop ? "vggt_crop" : "original";
}

SaladDescriptorExtractor::SaladDescriptorExtractor(const SaladOptions& options,
                                                   SaladInput input)
    : predictor_(std::make_unique<SaladPredictor>(options)), input_(input) {}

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
    const ImageU8& image = DecodedPixels(frame);
    images.push_back(input_ == SaladInput::kVggtCrop ? PreprocessImageU8(image)
                                                     : image);
  }
  const SaladDescriptors rows = predictor_->Describe(images);
  for (size_t i = 0; i < rows.size(); ++i) {
    descriptors.row(i) =
        Eigen::Map<const Eigen::RowVectorXf>(rows[i].data(), rows[i].size());
  }
  return descriptors;
}

}  // namespace vggt_slam
