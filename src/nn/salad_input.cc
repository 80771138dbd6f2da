// The bilinear torchvision transform (preprocess.h BilinearNormalizedBatch)
// and SALAD's use of it; no libtorch needed.
#include "vggt_slam/nn/salad.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {

ImageBatch BilinearNormalizedBatch(const std::vector<ImageU8>& images,
                                   int height,
                                   int width,
                                   const std::array<float, 3>& mean,
                                   const std::array<float, 3>& std,
                                   const std::string& model) {
  if (images.empty()) VGGT_SLAM_THROW_INPUT(model << ": no images to embed");
  if (height <= 0 || width <= 0) {
    VGGT_SLAM_THROW_INPUT(model << " input size " << width << "x" << height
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
        frame[c * plane + i] = (value - mean[c]) / std[c];
      }
    }
  }
  return batch;
}

ImageBatch SaladPreprocess(const std::vector<ImageU8>& images,
                           int height,
                           int width) {
  // torchvision's ImageNet statistics, as float32 like T.Normalize holds them.
  return BilinearNormalizedBatch(images,
                                 height,
                                 width,
                                 {0.485f, 0.456f, 0.406f},
                                 {0.229f, 0.224f, 0.225f},
                                 "SALAD");
}

}  // namespace vggt_slam
