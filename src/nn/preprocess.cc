#include "vggt_slam/nn/preprocess.h"

#include <algorithm>
#include <cmath>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/image.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {
namespace {

// round(side * (target / other) / multiple) * multiple (util/image.h).
int RoundedSide(int side, int other, const PreprocessOptions& options) {
  return ResizedSideRoundedToMultiple(
      side, other, options.target_size, options.multiple);
}

// Pastes `image` (3, h, w) centred into a white (3, height, width) canvas:
// offsets are (height - h) // 2 and (width - w) // 2 as in the reference.
ImageBatch PadWhite(const ImageBatch& image, int height, int width) {
  if (image.height == height && image.width == width) return image;
  ImageBatch out;
  out.num_images = 1;
  out.height = height;
  out.width = width;
  out.pixels.assign(out.FrameSize(), 1.0f);
  const int top = (height - image.height) / 2;
  const int left = (width - image.width) / 2;
  for (int c = 0; c < 3; ++c) {
    for (int y = 0; y < image.height; ++y) {
      const float* src =
          image.pixels.data() +
          (static_cast<size_t>(c) * image.height + y) * image.width;
      float* dst = out.pixels.data() +
                   (static_cast<size_t>(c) * height + top + y) * width + left;
      std::copy(src, src + image.width, dst);
    }
  }
  return out;
}

}  // namespace

PreprocessMode ParsePreprocessMode(const std::string& name) {
  if (name == "crop") return PreprocessMode::kCrop;
  if (name == "pad") return PreprocessMode::kPad;
  VGGT_SLAM_THROW_INPUT("unknown preprocessing mode '" << name
                                                       << "'; valid: crop, "
                                                          "pad");
}

bool PreprocessOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(multiple > 0, multiple, "> 0");
  VGGT_SLAM_CHECK_OPTION(target_size > 0 && target_size % multiple == 0,
                         target_size,
                         "a positive multiple of `multiple`");
  return true;
}

ResizedSize PreprocessResizedSize(int width,
                                  int height,
                                  const PreprocessOptions& options) {
  if (width <= 0 || height <= 0) {
    VGGT_SLAM_THROW_INPUT("cannot preprocess an empty image ("
                          << width << "x" << height << ")");
  }
  ResizedSize size;
  if (options.mode == PreprocessMode::kPad && height > width) {
    size.height = options.target_size;
    size.width = RoundedSide(width, height, options);
  } else {
    size.width = options.target_size;
    size.height = RoundedSide(height, width, options);
  }
  if (size.width <= 0 || size.height <= 0) {
    VGGT_SLAM_THROW_INPUT("a " << width << "x" << height
                               << " image is too elongated: it would be "
                                  "resized to "
                               << size.width << "x" << size.height);
  }
  return size;
}

ImageU8 PreprocessImageU8(const ImageU8& image,
                          const PreprocessOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("preprocessing: " << why);
  const ResizedSize size =
      PreprocessResizedSize(image.width, image.height, options);
  ImageU8 resized =
      ResizeBicubicPillow(ToRgbOnWhite(image), size.width, size.height);
  // Crop mode keeps the central target_size rows of a tall image.
  if (options.mode != PreprocessMode::kCrop ||
      resized.height <= options.target_size) {
    return resized;
  }
  const int first_row = (resized.height - options.target_size) / 2;
  const size_t row_bytes = static_cast<size_t>(resized.width) * 3;
  ImageU8 cropped(resized.width, options.target_size, 3);
  std::copy_n(resized.pixels.begin() + first_row * row_bytes,
              cropped.pixels.size(),
              cropped.pixels.begin());
  return cropped;
}

ImageBatch PreprocessImage(const ImageU8& image,
                           const PreprocessOptions& options) {
  const ImageU8 rgb = PreprocessImageU8(image, options);
  ImageBatch out;
  out.num_images = 1;
  out.height = rgb.height;
  out.width = rgb.width;
  out.pixels.resize(out.FrameSize());
  const size_t plane = static_cast<size_t>(rgb.height) * rgb.width;
  for (size_t i = 0; i < plane; ++i) {
    for (int c = 0; c < 3; ++c) {
      // torchvision's ToTensor: float32 division by 255.
      out.pixels[c * plane + i] =
          static_cast<float>(rgb.pixels[i * 3 + c]) / 255.0f;
    }
  }
  if (options.mode == PreprocessMode::kPad) {
    out = PadWhite(out, options.target_size, options.target_size);
  }
  return out;
}

ImageBatch PreprocessImages(const std::vector<ImageU8>& images,
                            const PreprocessOptions& options) {
  if (images.empty()) VGGT_SLAM_THROW_INPUT("no images to preprocess");
  std::vector<ImageBatch> singles;
  int height = 0;
  int width = 0;
  for (const ImageU8& image : images) {
    singles.push_back(PreprocessImage(image, options));
    height = std::max(height, singles.back().height);
    width = std::max(width, singles.back().width);
  }
  ImageBatch batch;
  batch.num_images = static_cast<int>(images.size());
  batch.height = height;
  batch.width = width;
  batch.pixels.reserve(batch.FrameSize() * images.size());
  for (const ImageBatch& single : singles) {
    const ImageBatch padded = PadWhite(single, height, width);
    batch.pixels.insert(
        batch.pixels.end(), padded.pixels.begin(), padded.pixels.end());
  }
  return batch;
}

}  // namespace vggt_slam
