// A plain 8-bit image and the pixel operations that must match Pillow bit for
// bit, because the networks were trained (and their fixtures produced) on
// images that went through Pillow: `Image.resize(..., BICUBIC)` (VGGT),
// `Image.resize(..., BILINEAR)` (SALAD) and `Image.alpha_composite` onto
// opaque white.
//
// Std-only, so that every module (io reads files into it, nn preprocesses it)
// can share it without pulling in an image library.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace vggt_slam {

// Interleaved 8-bit pixels, row-major: pixels[(y * width + x) * channels + c].
// channels: 1 gray, 2 gray+alpha, 3 RGB, 4 RGBA.
struct ImageU8 {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<uint8_t> pixels;

  ImageU8() = default;
  ImageU8(int width_px, int height_px, int num_channels, uint8_t fill = 0);

  bool empty() const { return pixels.empty(); }
  uint8_t& at(int x, int y, int c) {
    return pixels[(static_cast<size_t>(y) * width + x) * channels + c];
  }
  uint8_t at(int x, int y, int c) const {
    return pixels[(static_cast<size_t>(y) * width + x) * channels + c];
  }
};

// The length of side `side` of an image resized so that its other side
// (`other` pixels) becomes `target_other`, rounded to a multiple of
// `multiple` as VGGT's Python loader computes it: round(side * (target_other /
// other) / multiple) * multiple in float64, in that operation order, with
// Python's round (half to even), so that exact halves round the same way.
// E.g. 480 for a 640 x 480 image resized to width 518, multiple 14: 392.
// The one home of this rounding (nn preprocessing, io's grid mapping, the
// simulator's grid). Throws InternalError for non-positive arguments or a
// changed floating-point rounding mode.
int ResizedSideRoundedToMultiple(int side,
                                 int other,
                                 int target_other,
                                 int multiple);

// Pillow's resampling filters: BILINEAR is the triangle (support 1), BICUBIC
// cubic convolution with a = -0.5 (support 2).
enum class PillowFilter { kBilinear, kBicubic };

// Resizes like Pillow's 8-bit `Image.resize((width, height), filter)`: a
// separable filter whose support widens with the downscale factor
// (antialiasing), coefficients in 22-bit fixed point, the horizontal pass
// first with a clamped 8-bit intermediate, then the vertical pass; a pass
// whose size does not change is skipped. Works on any channel count (each
// channel independently). Throws InputError for a non-positive target size
// or an empty image.
ImageU8 ResizePillow(const ImageU8& image,
                     int width,
                     int height,
                     PillowFilter filter);

// ResizePillow with BICUBIC (VGGT's loader).
ImageU8 ResizeBicubicPillow(const ImageU8& image, int width, int height);

// Converts any channel layout to 3-channel RGB the way VGGT's loader does with
// Pillow: RGBA is alpha-composited onto opaque white (Pillow's integer
// `alpha_composite`), gray is replicated, a gray+alpha image drops its alpha
// (Pillow's "LA" -> "RGB" conversion ignores alpha), RGB is returned as is.
ImageU8 ToRgbOnWhite(const ImageU8& image);

// The same, but RGBA drops its alpha instead (Pillow's plain
// `convert("RGB")`, as SALAD's transform does).
ImageU8 ToRgbDroppingAlpha(const ImageU8& image);

}  // namespace vggt_slam
