#include "vggt_slam/util/image.h"

#include <algorithm>
#include <cfenv>
#include <cmath>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// Pillow keeps 8 bits for the result and 2 bits of headroom for filters with
// negative lobes: 32 - 8 - 2 fractional bits.
constexpr int kPrecisionBits = 32 - 8 - 2;

double CubicKernel(double x) {
  constexpr double a = -0.5;
  x = std::abs(x);
  if (x < 1.0) return ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0;
  if (x < 2.0) return (((x - 5.0) * x + 8.0) * x - 4.0) * a;
  return 0.0;
}

double TriangleKernel(double x) {
  x = std::abs(x);
  return x < 1.0 ? 1.0 - x : 0.0;
}

struct Filter {
  double (*kernel)(double);
  double support;  // half-width at scale 1, in input samples
};

Filter FilterOf(PillowFilter filter) {
  switch (filter) {
    case PillowFilter::kBilinear:
      return {TriangleKernel, 1.0};
    case PillowFilter::kBicubic:
      return {CubicKernel, 2.0};
  }
  VGGT_SLAM_CHECK(false, "unknown filter " << static_cast<int>(filter));
  return {};
}

// Fixed-point filter taps of one output line: input indices
// [first, first + taps.size()) with their integer weights.
struct Taps {
  int first = 0;
  std::vector<int32_t> weights;
};

// One set of taps per output sample, for resampling `in_size` samples to
// `out_size` over the full input extent.
std::vector<Taps> ComputeTaps(int in_size, int out_size, const Filter& filter) {
  const double scale = static_cast<double>(in_size) / out_size;
  // Downscaling stretches the kernel so that it also low-pass filters.
  const double filter_scale = std::max(scale, 1.0);
  const double support = filter.support * filter_scale;
  const double inv_filter_scale = 1.0 / filter_scale;
  std::vector<Taps> result(out_size);
  std::vector<double> weights;
  for (int i = 0; i < out_size; ++i) {
    const double center = (i + 0.5) * scale;
    // Truncation toward zero (not floor) is what Pillow does; negative values
    // are clamped to 0 right after, so the two agree.
    const int first = std::max(static_cast<int>(center - support + 0.5), 0);
    const int end = std::min(static_cast<int>(center + support + 0.5), in_size);
    weights.assign(std::max(end - first, 0), 0.0);
    double sum = 0.0;
    for (size_t k = 0; k < weights.size(); ++k) {
      weights[k] = filter.kernel((k + first - center + 0.5) * inv_filter_scale);
      sum += weights[k];
    }
    Taps& taps = result[i];
    taps.first = first;
    taps.weights.resize(weights.size());
    for (size_t k = 0; k < weights.size(); ++k) {
      const double w = sum != 0.0 ? weights[k] / sum : weights[k];
      // Round half away from zero, as Pillow's normalize_coeffs_8bpc.
      const double scaled = w * (1 << kPrecisionBits);
      taps.weights[k] =
          static_cast<int32_t>(scaled < 0 ? scaled - 0.5 : scaled + 0.5);
    }
  }
  return result;
}

// Sums start at one half (rounding) and stay within int32, as Pillow's do:
// its 2 bits of headroom cover the filters' negative lobes.
constexpr int32_t kHalf = 1 << (kPrecisionBits - 1);

uint8_t ClampFixedPoint(int32_t sum) {
  // An arithmetic shift, i.e. floor division, like Pillow's clip8.
  return static_cast<uint8_t>(std::clamp(sum >> kPrecisionBits, 0, 255));
}

// One output row of the horizontal pass, for kChannels interleaved channels
// (a constant, so that the per-channel sums stay in registers).
template <int kChannels>
void ResampleRow(const uint8_t* row,
                 const std::vector<Taps>& taps,
                 uint8_t* dst) {
  for (const Taps& t : taps) {
    const uint8_t* src = row + static_cast<size_t>(t.first) * kChannels;
    int32_t sums[kChannels];
    std::fill(sums, sums + kChannels, kHalf);
    for (const int32_t weight : t.weights) {
      for (int c = 0; c < kChannels; ++c) sums[c] += src[c] * weight;
      src += kChannels;
    }
    for (int c = 0; c < kChannels; ++c) *dst++ = ClampFixedPoint(sums[c]);
  }
}

// Resamples rows [row_begin, row_end) of `in` horizontally to `width`.
ImageU8 ResampleHorizontal(const ImageU8& in,
                           const std::vector<Taps>& taps,
                           int row_begin,
                           int row_end) {
  const int width = static_cast<int>(taps.size());
  ImageU8 out(width, row_end - row_begin, in.channels);
  const size_t in_stride = static_cast<size_t>(in.width) * in.channels;
  const size_t out_stride = static_cast<size_t>(width) * in.channels;
  for (int y = row_begin; y < row_end; ++y) {
    const uint8_t* row = in.pixels.data() + y * in_stride;
    uint8_t* dst = out.pixels.data() + (y - row_begin) * out_stride;
    switch (in.channels) {
      case 1:
        ResampleRow<1>(row, taps, dst);
        break;
      case 3:
        ResampleRow<3>(row, taps, dst);
        break;
      case 4:
        ResampleRow<4>(row, taps, dst);
        break;
      default:
        // Other channel counts: one channel at a time.
        for (int x = 0; x < width; ++x) {
          const Taps& t = taps[x];
          for (int c = 0; c < in.channels; ++c) {
            int32_t sum = kHalf;
            for (size_t k = 0; k < t.weights.size(); ++k) {
              sum += row[(t.first + k) * in.channels + c] * t.weights[k];
            }
            *dst++ = ClampFixedPoint(sum);
          }
        }
    }
  }
  return out;
}

// Resamples `in` vertically to `height`; `taps` index rows of `in` after
// subtracting `row_offset`. Row by row, so that the sums vectorise.
ImageU8 ResampleVertical(const ImageU8& in,
                         const std::vector<Taps>& taps,
                         int row_offset) {
  const int height = static_cast<int>(taps.size());
  ImageU8 out(in.width, height, in.channels);
  const size_t stride = static_cast<size_t>(in.width) * in.channels;
  std::vector<int32_t> sums(stride);
  for (int y = 0; y < height; ++y) {
    const Taps& t = taps[y];
    std::fill(sums.begin(), sums.end(), kHalf);
    for (size_t k = 0; k < t.weights.size(); ++k) {
      const uint8_t* src =
          in.pixels.data() +
          (static_cast<size_t>(t.first - row_offset) + k) * stride;
      const int32_t weight = t.weights[k];
      for (size_t i = 0; i < stride; ++i) sums[i] += src[i] * weight;
    }
    uint8_t* dst = out.pixels.data() + static_cast<size_t>(y) * stride;
    for (size_t i = 0; i < stride; ++i) dst[i] = ClampFixedPoint(sums[i]);
  }
  return out;
}

// Pillow's SHIFTFORDIV255: x / 255 for the ranges used below.
uint32_t ShiftDiv255(uint32_t x) { return ((x >> 8) + x) >> 8; }

// Pillow's integer "src over dst" for an opaque white destination.
uint8_t CompositeOverWhite(uint8_t value, uint8_t alpha) {
  constexpr uint32_t kBits = 7;  // Pillow's AlphaComposite precision
  constexpr uint32_t kWhite = 255;
  const uint32_t blend = kWhite * (255 - alpha);
  const uint32_t out_alpha_255 = alpha * 255u + blend;
  const uint32_t coef1 = alpha * 255u * 255u * (1u << kBits) / out_alpha_255;
  const uint32_t coef2 = 255u * (1u << kBits) - coef1;
  const uint32_t mixed = value * coef1 + kWhite * coef2;
  return static_cast<uint8_t>(ShiftDiv255(mixed + (0x80u << kBits)) >> kBits);
}

}  // namespace

ImageU8::ImageU8(int width_px, int height_px, int num_channels, uint8_t fill)
    : width(width_px),
      height(height_px),
      channels(num_channels),
      pixels(static_cast<size_t>(width_px) * height_px * num_channels, fill) {}

ImageU8 ResizePillow(const ImageU8& image,
                     int width,
                     int height,
                     PillowFilter filter) {
  if (image.empty() || image.width <= 0 || image.height <= 0) {
    VGGT_SLAM_THROW_INPUT("cannot resize an empty image");
  }
  if (width <= 0 || height <= 0) {
    VGGT_SLAM_THROW_INPUT("cannot resize an image to " << width << "x" << height
                                                       << " pixels");
  }
  const bool need_horizontal = width != image.width;
  const bool need_vertical = height != image.height;
  if (!need_horizontal && !need_vertical) return image;
  const Filter kernel = FilterOf(filter);
  const std::vector<Taps> vertical_taps =
      ComputeTaps(image.height, height, kernel);
  if (!need_horizontal) return ResampleVertical(image, vertical_taps, 0);
  // Only the rows the vertical pass reads need the horizontal pass.
  const int row_begin = vertical_taps.front().first;
  const int row_end = vertical_taps.back().first +
                      static_cast<int>(vertical_taps.back().weights.size());
  ImageU8 horizontal = ResampleHorizontal(
      image, ComputeTaps(image.width, width, kernel), row_begin, row_end);
  if (!need_vertical) return horizontal;
  return ResampleVertical(horizontal, vertical_taps, row_begin);
}

ImageU8 ResizeBicubicPillow(const ImageU8& image, int width, int height) {
  return ResizePillow(image, width, height, PillowFilter::kBicubic);
}

namespace {

ImageU8 ToRgb(const ImageU8& image, bool composite_on_white) {
  if (image.channels == 3) return image;
  if (image.channels < 1 || image.channels > 4) {
    VGGT_SLAM_THROW_INPUT("cannot convert an image with " << image.channels
                                                          << " channels to "
                                                             "RGB");
  }
  ImageU8 rgb(image.width, image.height, 3);
  const size_t num_pixels = static_cast<size_t>(image.width) * image.height;
  for (size_t i = 0; i < num_pixels; ++i) {
    const uint8_t* in = image.pixels.data() + i * image.channels;
    uint8_t* out = rgb.pixels.data() + i * 3;
    if (image.channels == 4) {
      for (int c = 0; c < 3; ++c) {
        out[c] = !composite_on_white ? in[c]
                 : in[3] == 0        ? 255
                                     : CompositeOverWhite(in[c], in[3]);
      }
    } else {
      out[0] = out[1] = out[2] = in[0];
    }
  }
  return rgb;
}

}  // namespace

ImageU8 ToRgbOnWhite(const ImageU8& image) {
  return ToRgb(image, /*composite_on_white=*/true);
}

ImageU8 ToRgbDroppingAlpha(const ImageU8& image) {
  return ToRgb(image, /*composite_on_white=*/false);
}

int ResizedSideRoundedToMultiple(int side,
                                 int other,
                                 int target_other,
                                 int multiple) {
  VGGT_SLAM_CHECK(side > 0 && other > 0 && target_other > 0 && multiple > 0,
                  "sizes must be positive: side " << side << ", other " << other
                                                  << ", target " << target_other
                                                  << ", multiple " << multiple);
  // nearbyint honours the current rounding mode, which is Python's
  // round-half-to-even unless someone changed it.
  VGGT_SLAM_CHECK(std::fegetround() == FE_TONEAREST,
                  "the floating-point rounding mode was changed");
  const double ratio =
      static_cast<double>(target_other) / static_cast<double>(other);
  const double in_multiples =
      static_cast<double>(side) * ratio / static_cast<double>(multiple);
  return static_cast<int>(std::nearbyint(in_multiples)) * multiple;
}

}  // namespace vggt_slam
