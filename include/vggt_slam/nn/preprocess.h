// VGGT's reference image loader (vggt/utils/load_fn.py,
// load_and_preprocess_images), reproduced bit for bit on decoded 8-bit
// images: RGBA composited onto white, width (crop) or long side (pad) resized
// to 518 px with Pillow's bicubic filter, the other side rounded to a
// multiple of 14 with Python's half-to-even round(), then centre-cropped
// (crop) or padded with white (pad); images of different shapes are padded
// with white to the largest.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "vggt_slam/util/image.h"

namespace vggt_slam {

enum class PreprocessMode { kCrop, kPad };

// "crop" | "pad"; throws InputError otherwise.
PreprocessMode ParsePreprocessMode(const std::string& name);

struct PreprocessOptions {
  PreprocessMode mode = PreprocessMode::kCrop;  // METHOD.md §3 uses crop
  int target_size = 518;  // output width (crop) or long side (pad), pixels
  int multiple = 14;      // the other side is rounded to a multiple of this

  bool Check(std::string* why) const;
};

// The resized (height, width) of a width x height image before cropping or
// padding, exactly as the reference computes it.
struct ResizedSize {
  int width = 0;
  int height = 0;
};
ResizedSize PreprocessResizedSize(int width,
                                  int height,
                                  const PreprocessOptions& options = {});

// A batch of network inputs: (num_images, 3, height, width) float32 RGB in
// [0, 1], row-major.
struct ImageBatch {
  int num_images = 0;
  int height = 0;
  int width = 0;
  std::vector<float> pixels;

  size_t FrameSize() const { return static_cast<size_t>(3) * height * width; }
};

// The reference loader's resized and (crop mode) centre-cropped RGB image,
// before ToTensor and without pad mode's white padding: PreprocessImage's
// pixels in crop mode are exactly these values / 255 (Pillow resizes in 8
// bits). Throws InputError like PreprocessImage.
ImageU8 PreprocessImageU8(const ImageU8& image,
                          const PreprocessOptions& options = {});

// One image before batching: (3, height, width) in [0, 1].
ImageBatch PreprocessImage(const ImageU8& image,
                           const PreprocessOptions& options = {});

// The whole reference loader for a list of images. Throws InputError for an
// empty list or empty images.
ImageBatch PreprocessImages(const std::vector<ImageU8>& images,
                            const PreprocessOptions& options = {});

// The torchvision transform shared by SALAD and PE-Core: Pillow's
// convert("RGB") (alpha dropped, gray replicated), Pillow BILINEAR resize to
// exactly width x height (aspect ratio not kept), ToTensor (float32 / 255),
// then (x - mean) / std per channel in float32, as T.Normalize. `model`
// names the caller in errors. Throws InputError for an empty list, an empty
// image or a non-positive size.
ImageBatch BilinearNormalizedBatch(const std::vector<ImageU8>& images,
                                   int height,
                                   int width,
                                   const std::array<float, 3>& mean,
                                   const std::array<float, 3>& std,
                                   const std::string& model);

}  // namespace vggt_slam
