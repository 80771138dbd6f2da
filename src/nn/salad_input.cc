// SALAD's input transform (salad.h SaladPreprocess); no libtorch needed.
#include "vggt_slam/nn/salad.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// torchvision's ImageNet statistics, as float32 like T.Normalize holds them.
constexpr float kMean[3] = {0.485f, 0.456f, 0.406f};
constexpr float kStd[3] = {0.229f, 0.224f, 0.225f};

}  // namespace

ImageBatch SaladPreprocess(const std::vector<ImageU8>& images,
                           int height,
                           int width) {
  if (images.empty()) VGGT_SLAM_THROW_INPUT("no images to describe");
  if (height <= 0 || width <= 0) {
    VGGT_SLAM_THROW_INPUT("SALAD input size " << width << "x" << height
                                              << " must be positive");
  }
  ImageBatch batch;
  batch.num_images = static_cast<int>(images.size());
  batch.height = height;
  batch.width = width;
  batch.pixels.resize(batch.FrameSize() * images.size());
  const size_t plane = static_cast<size_t>(height) * width;
  for (size_t n = 0; n < images.size(); ++n) {
    const ImageU8 resized = ResizePillow(
        ToRgbDroppingAlpha(images[n]), width, height, PillowFilter::kBilinear);
    float* frame = batch.pixels.data() + n * batch.FrameSize();
    for (size_t i = 0; i < plane; ++i) {
      for (int c = 0; c < 3; ++c) {
        // ToTensor (float32 / 255), then (x - mean) / std, in that order.
        const float value =
            static_cast<float>(resized.pixels[i * 3 + c]) / 255.0f;
        frame[c * plane + i] = (value - kMean[c]) / kStd[c];
      }
    }
  }
  return batch;
}

}  // namespace vggt_slam
