#include "lucas_kanade.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>

#include "vggt_slam/util/error.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define VGGT_SLAM_LK_AVX2 1
#endif

namespace vggt_slam {
namespace {

// OpenCV's fixed point: bilinear weights in 14 bits; window values keep 5
// fractional bits (1/32 grey level); the normal equations' sums are scaled
// by 2^-20 before the float solve.
constexpr int kWeightBits = 14;
constexpr int kValueShift = kWeightBits - 5;
constexpr int kGradientShift = kWeightBits;
constexpr float kSumScale = 1.f / (1 << 20);
constexpr int kChunk = 8;
constexpr int kPlanes = 3;  // value, d/dx, d/dy
// The AVX2 kernels keep a row's chunks in registers: windows up to 128 px.
constexpr int kMaxFastChunks = 16;
// The most one int32 lane gains from one madd of (frame - keyframe) values
// (|.| <= 255 * 32) and gradients (|.| <= 16 * 255, Scharr's sum of weights).
constexpr int64_t kMaxPairProduct = 2 * (255 * 32) * (16 * 255);

struct Weights {
  int w00 = 0, w01 = 0, w10 = 0, w11 = 0;
};

// The weights of the four pixels around (floor + a, floor + b), rounded as
// OpenCV's cvRound does (to nearest, ties to even) so that they sum to 2^14.
Weights BilinearWeights(float a, float b) {
  constexpr float kOne = 1 << kWeightBits;
  Weights weights;
  weights.w00 = static_cast<int>(std::lrint((1.f - a) * (1.f - b) * kOne));
  weights.w01 = static_cast<int>(std::lrint(a * (1.f - b) * kOne));
  weights.w10 = static_cast<int>(std::lrint((1.f - a) * b * kOne));
  weights.w11 = (1 << kWeightBits) - weights.w00 - weights.w01 - weights.w10;
  return weights;
}

// One image plane as the kernels read it: the level's pixel (0, 0) inside a
// border of at least the window size, and the row step in elements.
template <typename T>
struct Plane {
  const T* origin = nullptr;
  ptrdiff_t step = 0;
  const T* At(int x, int y) const { return origin + y * step + x; }
};

// What the window kernels need to know about the layout (lucas_kanade.h).
struct Layout {
  const int* chunk_starts = nullptr;
  int num_chunks = 0;
  int rows = 0;
  int padded_width = 0;  // num_chunks * kChunk
  // The first column of chunk c that an earlier chunk has not covered.
  int FirstNewColumn(int c) const {
    return c == 0 ? 0 : chunk_starts[c - 1] + kChunk - chunk_starts[c];
  }
};

Layout LayoutOf(const std::vector<int>& chunk_starts, int window) {
  const int num_chunks = static_cast<int>(chunk_starts.size());
  return Layout{chunk_starts.data(), num_chunks, window, num_chunks * kChunk};
}

struct TensorSums {
  int64_t a11 = 0, a12 = 0, a22 = 0;
};

template <typename T>
int Interpolate(const T* p, ptrdiff_t step, const Weights& w, int shift) {
  const int sum =
      p[0] * w.w00 + p[1] * w.w01 + p[step] * w.w10 + p[step + 1] * w.w11;
  return (sum + (1 << (shift - 1))) >> shift;
}

// The keyframe's window at `corner` (its top-left pixel): values and
// gradients in the padded layout, and the structure tensor's exact sums.
TensorSums InterpolateWindowPortable(Plane<uint8_t> image,
                                     Plane<int16_t> dx,
                                     Plane<int16_t> dy,
                                     cv::Point corner,
                                     const Weights& w,
                                     const Layout& layout,
                                     int16_t* out) {
  TensorSums sums;
  for (int y = 0; y < layout.rows; ++y) {
    int16_t* values = out + y * kPlanes * layout.padded_width;
    int16_t* gx = values + layout.padded_width;
    int16_t* gy = gx + layout.padded_width;
    for (int c = 0; c < layout.num_chunks; ++c) {
      const int first_new = layout.FirstNewColumn(c);
      for (int k = 0; k < kChunk; ++k) {
        const int x = corner.x + layout.chunk_starts[c] + k;
        const int i = c * kChunk + k;
        values[i] = static_cast<int16_t>(
            Interpolate(image.At(x, corner.y + y), image.step, w, kValueShift));
        const bool counts = k >= first_new;
        gx[i] = counts
                    ? static_cast<int16_t>(Interpolate(
                          dx.At(x, corner.y + y), dx.step, w, kGradientShift))
                    : 0;
        gy[i] = counts
                    ? static_cast<int16_t>(Interpolate(
                          dy.At(x, corner.y + y), dy.step, w, kGradientShift))
                    : 0;
        sums.a11 += gx[i] * gx[i];
        sums.a12 += gx[i] * gy[i];
        sums.a22 += gy[i] * gy[i];
      }
    }
  }
  return sums;
}

// Sums over the window of (frame - keyframe) times each gradient, the frame
// sampled with its window's top-left pixel at `frame`.
void MismatchSumsPortable(const uint8_t* frame,
                          ptrdiff_t step,
                          const Weights& w,
                          const int16_t* window,
                          const Layout& layout,
                          int64_t* b1,
                          int64_t* b2) {
  int64_t sum1 = 0, sum2 = 0;
  for (int y = 0; y < layout.rows; ++y) {
    const int16_t* values = window + y * kPlanes * layout.padded_width;
    const int16_t* gx = values + layout.padded_width;
    const int16_t* gy = gx + layout.padded_width;
    const uint8_t* row = frame + y * step;
    for (int c = 0; c < layout.num_chunks; ++c) {
      for (int k = 0; k < kChunk; ++k) {
        const int i = c * kChunk + k;
        const int diff =
            Interpolate(
                row + layout.chunk_starts[c] + k, step, w, kValueShift) -
            values[i];
        sum1 += diff * gx[i];
        sum2 += diff * gy[i];
      }
    }
  }
  *b1 = sum1;
  *b2 = sum2;
}

#ifdef VGGT_SLAM_LK_AVX2
#define VGGT_SLAM_AVX2 __attribute__((target("avx2")))

VGGT_SLAM_AVX2 inline __m256i Load256(const int16_t* p) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
}

VGGT_SLAM_AVX2 inline __m128i Load128(const int16_t* p) {
  return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
}

// (p[k], p[k + 1]) for k = 0..7, as 16 int16.
VGGT_SLAM_AVX2 inline __m256i PixelPairs(const uint8_t* p) {
  const __m128i left = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
  const __m128i right =
      _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + 1));
  return _mm256_cvtepu8_epi16(_mm_unpacklo_epi8(left, right));
}

VGGT_SLAM_AVX2 inline __m256i PixelPairs(const int16_t* p) {
  const __m128i left = Load128(p);
  const __m128i right = Load128(p + 1);
  return _mm256_set_m128i(_mm_unpackhi_epi16(left, right),
                          _mm_unpacklo_epi16(left, right));
}

// The 8 interpolated int32 values of a chunk from its two rows' pairs.
template <int kShift>
VGGT_SLAM_AVX2 inline __m256i InterpolateChunk(__m256i top,
                                               __m256i bottom,
                                               __m256i top_weights,
                                               __m256i bottom_weights) {
  const __m256i sum =
      _mm256_add_epi32(_mm256_madd_epi16(top, top_weights),
                       _mm256_madd_epi16(bottom, bottom_weights));
  return _mm256_srai_epi32(
      _mm256_add_epi32(sum, _mm256_set1_epi32(1 << (kShift - 1))), kShift);
}

VGGT_SLAM_AVX2 inline __m128i Narrow(__m256i v) {
  return _mm_packs_epi32(_mm256_castsi256_si128(v),
                         _mm256_extracti128_si256(v, 1));
}

// Two chunks' int32 values as 16 int16 in column order.
VGGT_SLAM_AVX2 inline __m256i Narrow(__m256i first, __m256i second) {
  return _mm256_permute4x64_epi64(_mm256_packs_epi32(first, second), 0xD8);
}

VGGT_SLAM_AVX2 inline __m256i PairWeights(int left, int right) {
  return _mm256_set1_epi32(static_cast<int>(
      (static_cast<uint32_t>(right) << 16) | static_cast<uint16_t>(left)));
}

VGGT_SLAM_AVX2 inline int64_t SumLanes(__m256i v) {
  const __m128i sum =
      _mm_add_epi64(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  return _mm_cvtsi128_si64(sum) + _mm_extract_epi64(sum, 1);
}

VGGT_SLAM_AVX2 inline __m256i Widen(__m256i v) {
  return _mm256_add_epi64(
      _mm256_cvtepi32_epi64(_mm256_castsi256_si128(v)),
      _mm256_cvtepi32_epi64(_mm256_extracti128_si256(v, 1)));
}

// lanes += the pairwise sums of diff * gradient (exact: madd of int16).
VGGT_SLAM_AVX2 inline void AddProducts(__m256i diff,
                                       const int16_t* gradient,
                                       __m256i* lanes) {
  *lanes = _mm256_add_epi32(*lanes, _mm256_madd_epi16(diff, Load256(gradient)));
}

VGGT_SLAM_AVX2 inline void AddProducts(__m128i diff,
                                       const int16_t* gradient,
                                       __m128i* lanes) {
  *lanes = _mm_add_epi32(*lanes, _mm_madd_epi16(diff, Load128(gradient)));
}

// Adds the int32 lanes of a pair of chunks and of an odd chunk to the int64
// sum, and clears them.
VGGT_SLAM_AVX2 inline void FlushLanes(__m256i* sum,
                                      __m256i* lanes,
                                      __m128i* odd) {
  *sum = _mm256_add_epi64(
      *sum, _mm256_add_epi64(Widen(*lanes), _mm256_cvtepi32_epi64(*odd)));
  *lanes = _mm256_setzero_si256();
  *odd = _mm_setzero_si128();
}

VGGT_SLAM_AVX2 TensorSums InterpolateWindowAvx2(Plane<uint8_t> image,
                                                Plane<int16_t> dx,
                                                Plane<int16_t> dy,
                                                cv::Point corner,
                                                const Weights& w,
                                                const Layout& layout,
                                                int16_t* out) {
  const __m256i top_weights = PairWeights(w.w00, w.w01);
  const __m256i bottom_weights = PairWeights(w.w10, w.w11);
  __m256i a11 = _mm256_setzero_si256(), a12 = a11, a22 = a11;
  for (int y = 0; y < layout.rows; ++y) {
    int16_t* values = out + y * kPlanes * layout.padded_width;
    int16_t* gx = values + layout.padded_width;
    int16_t* gy = gx + layout.padded_width;
    __m128i row11 = _mm_setzero_si128(), row12 = row11, row22 = row11;
    for (int c = 0; c < layout.num_chunks; ++c) {
      const int x = corner.x + layout.chunk_starts[c];
      const int top = corner.y + y;
      const __m128i value =
          Narrow(InterpolateChunk<kValueShift>(PixelPairs(image.At(x, top)),
                                               PixelPairs(image.At(x, top + 1)),
                                               top_weights,
                                               bottom_weights));
      __m128i gradient_x =
          Narrow(InterpolateChunk<kGradientShift>(PixelPairs(dx.At(x, top)),
                                                  PixelPairs(dx.At(x, top + 1)),
                                                  top_weights,
                                                  bottom_weights));
      __m128i gradient_y =
          Narrow(InterpolateChunk<kGradientShift>(PixelPairs(dy.At(x, top)),
                                                  PixelPairs(dy.At(x, top + 1)),
                                                  top_weights,
                                                  bottom_weights));
      // Columns an earlier chunk covered get zero gradients.
      const __m128i lane = _mm_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7);
      const __m128i counts = _mm_cmpgt_epi16(
          lane,
          _mm_set1_epi16(static_cast<int16_t>(layout.FirstNewColumn(c) - 1)));
      gradient_x = _mm_and_si128(gradient_x, counts);
      gradient_y = _mm_and_si128(gradient_y, counts);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(values + c * kChunk), value);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(gx + c * kChunk), gradient_x);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(gy + c * kChunk), gradient_y);
      row11 = _mm_add_epi32(row11, _mm_madd_epi16(gradient_x, gradient_x));
      row12 = _mm_add_epi32(row12, _mm_madd_epi16(gradient_x, gradient_y));
      row22 = _mm_add_epi32(row22, _mm_madd_epi16(gradient_y, gradient_y));
    }
    // A row's lanes hold at most num_chunks * 2 * 4080^2: widened per row.
    a11 = _mm256_add_epi64(a11, _mm256_cvtepi32_epi64(row11));
    a12 = _mm256_add_epi64(a12, _mm256_cvtepi32_epi64(row12));
    a22 = _mm256_add_epi64(a22, _mm256_cvtepi32_epi64(row22));
  }
  return TensorSums{SumLanes(a11), SumLanes(a12), SumLanes(a22)};
}

// kNumChunks > 0: the layout's chunk count, known at compile time (the
// default window has 3); 0: read from the layout.
template <int kNumChunks>
VGGT_SLAM_AVX2 void MismatchSumsAvx2(const uint8_t* frame,
                                     ptrdiff_t step,
                                     const Weights& w,
                                     const int16_t* window,
                                     const Layout& layout,
                                     int64_t* b1,
                                     int64_t* b2) {
  const int num_chunks = kNumChunks > 0 ? kNumChunks : layout.num_chunks;
  // Every pair of chunks adds to the same lanes; they are widened to int64
  // before they can overflow.
  const int flush_rows = static_cast<int>(
      std::max<int64_t>(1,
                        std::numeric_limits<int32_t>::max() /
                            (std::max(num_chunks / 2, 1) * kMaxPairProduct)));
  const int* starts = layout.chunk_starts;
  const __m256i top_weights = PairWeights(w.w00, w.w01);
  const __m256i bottom_weights = PairWeights(w.w10, w.w11);
  // Each row's bottom pairs are the next row's top pairs.
  __m256i top[kMaxFastChunks];
  for (int c = 0; c < num_chunks; ++c) top[c] = PixelPairs(frame + starts[c]);
  __m256i sum1 = _mm256_setzero_si256(), sum2 = sum1;
  __m256i lanes1 = sum1, lanes2 = sum1;
  __m128i odd1 = _mm_setzero_si128(), odd2 = odd1;
  for (int y = 0; y < layout.rows; ++y) {
    const uint8_t* next = frame + (y + 1) * step;
    const int16_t* values = window + y * kPlanes * layout.padded_width;
    const int16_t* gx = values + layout.padded_width;
    const int16_t* gy = gx + layout.padded_width;
    int c = 0;
    for (; c + 1 < num_chunks; c += 2) {
      const __m256i bottom0 = PixelPairs(next + starts[c]);
      const __m256i bottom1 = PixelPairs(next + starts[c + 1]);
      const __m256i sampled =
          Narrow(InterpolateChunk<kValueShift>(
                     top[c], bottom0, top_weights, bottom_weights),
                 InterpolateChunk<kValueShift>(
                     top[c + 1], bottom1, top_weights, bottom_weights));
      top[c] = bottom0;
      top[c + 1] = bottom1;
      const __m256i diff =
          _mm256_sub_epi16(sampled, Load256(values + c * kChunk));
      AddProducts(diff, gx + c * kChunk, &lanes1);
      AddProducts(diff, gy + c * kChunk, &lanes2);
    }
    if (c < num_chunks) {
      const __m256i bottom = PixelPairs(next + starts[c]);
      const __m128i sampled = Narrow(InterpolateChunk<kValueShift>(
          top[c], bottom, top_weights, bottom_weights));
      top[c] = bottom;
      const __m128i diff = _mm_sub_epi16(sampled, Load128(values + c * kChunk));
      AddProducts(diff, gx + c * kChunk, &odd1);
      AddProducts(diff, gy + c * kChunk, &odd2);
    }
    if ((y + 1) % flush_rows == 0) {
      FlushLanes(&sum1, &lanes1, &odd1);
      FlushLanes(&sum2, &lanes2, &odd2);
    }
  }
  FlushLanes(&sum1, &lanes1, &odd1);
  FlushLanes(&sum2, &lanes2, &odd2);
  *b1 = SumLanes(sum1);
  *b2 = SumLanes(sum2);
}

bool CpuHasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}
#endif  // VGGT_SLAM_LK_AVX2

using MismatchSums = void (*)(const uint8_t*,
                              ptrdiff_t,
                              const Weights&,
                              const int16_t*,
                              const Layout&,
                              int64_t*,
                              int64_t*);
using WindowInterpolation = TensorSums (*)(Plane<uint8_t>,
                                           Plane<int16_t>,
                                           Plane<int16_t>,
                                           cv::Point,
                                           const Weights&,
                                           const Layout&,
                                           int16_t*);

bool UseFastKernels(LucasKanadeKernel kernel, int num_chunks) {
#ifdef VGGT_SLAM_LK_AVX2
  return kernel == LucasKanadeKernel::kFastest && CpuHasAvx2() &&
         num_chunks <= kMaxFastChunks;
#else
  (void)kernel;
  (void)num_chunks;
  return false;
#endif
}

MismatchSums ChooseMismatchSums(LucasKanadeKernel kernel, int num_chunks) {
#ifdef VGGT_SLAM_LK_AVX2
  if (UseFastKernels(kernel, num_chunks)) {
    switch (num_chunks) {
      case 2:
        return &MismatchSumsAvx2<2>;
      case 3:
        return &MismatchSumsAvx2<3>;
      case 4:
        return &MismatchSumsAvx2<4>;
      default:
        return &MismatchSumsAvx2<0>;
    }
  }
#endif
  (void)kernel;
  (void)num_chunks;
  return &MismatchSumsPortable;
}

WindowInterpolation ChooseWindowInterpolation(LucasKanadeKernel kernel,
                                              int num_chunks) {
#ifdef VGGT_SLAM_LK_AVX2
  if (UseFastKernels(kernel, num_chunks)) return &InterpolateWindowAvx2;
#endif
  (void)kernel;
  (void)num_chunks;
  return &InterpolateWindowPortable;
}

// The pixel at the window's top-left corner for a window centred on `p`,
// and where `p` falls between pixels (OpenCV's cvFloor).
cv::Point WindowCorner(cv::Point2f top_left) {
  return cv::Point(static_cast<int>(std::floor(top_left.x)),
                   static_cast<int>(std::floor(top_left.y)));
}

// What OpenCV subtracts from a point to get its window's top-left corner.
cv::Point2f HalfWindow(int window) {
  return cv::Point2f((window - 1) * 0.5f, (window - 1) * 0.5f);
}

bool InsideBorder(cv::Point corner, int window, cv::Size level) {
  return corner.x >= -window && corner.x < level.width && corner.y >= -window &&
         corner.y < level.height;
}

}  // namespace

bool LucasKanadeTemplate::HasFastKernels() {
#ifdef VGGT_SLAM_LK_AVX2
  return CpuHasAvx2();
#else
  return false;
#endif
}

LucasKanadeTemplate::LucasKanadeTemplate(
    const cv::Mat& keyframe,
    const std::vector<cv::Point2f>& corners,
    const LucasKanadeOptions& options,
    LucasKanadeKernel kernel)
    : options_(options), size_(keyframe.size()), corners_(corners) {
  if (keyframe.empty() || keyframe.type() != CV_8UC1) {
    VGGT_SLAM_THROW_INPUT(
        "Lucas-Kanade keyframe: expected a non-empty "
        "8-bit grey image");
  }
  const int window = options_.window_px;
  if (window < kChunk) {
    VGGT_SLAM_THROW_INPUT("Lucas-Kanade window of "
                          << window << " px: must be >= " << kChunk);
  }
  for (int start = 0; start < window; start += kChunk) {
    chunk_starts_.push_back(std::min(start, window - kChunk));
  }
  values_per_window_ = static_cast<size_t>(window) * kPlanes *
                       LayoutOf(chunk_starts_, window).padded_width;
  const Layout layout = LayoutOf(chunk_starts_, window);

  std::vector<cv::Mat> pyramid;
  max_level_ = cv::buildOpticalFlowPyramid(keyframe,
                                           pyramid,
                                           cv::Size(window, window),
                                           options_.max_level,
                                           /*withDerivatives=*/true,
                                           cv::BORDER_REFLECT_101,
                                           cv::BORDER_CONSTANT,
                                           /*tryReuseInputImage=*/false);
  const int num_levels = max_level_ + 1;
  windows_.resize(corners_.size() * num_levels);
  values_.resize(windows_.size() * values_per_window_);
  const WindowInterpolation interpolate =
      ChooseWindowInterpolation(kernel, layout.num_chunks);
  const cv::Point2f half_window = HalfWindow(window);
  for (int level = 0; level < num_levels; ++level) {
    const cv::Mat& image = pyramid[2 * level];
    // The gradients as two planes, with the zero border OpenCV gives them.
    cv::Mat bordered = pyramid[2 * level + 1];
    bordered.adjustROI(window, window, window, window);
    cv::Mat gradients[2];
    cv::split(bordered, gradients);
    const Plane<uint8_t> values{image.ptr<uint8_t>(),
                                static_cast<ptrdiff_t>(image.step1())};
    const Plane<int16_t> dx{gradients[0].ptr<int16_t>(window) + window,
                            static_cast<ptrdiff_t>(gradients[0].step1())};
    const Plane<int16_t> dy{gradients[1].ptr<int16_t>(window) + window,
                            static_cast<ptrdiff_t>(gradients[1].step1())};
    const float scale = static_cast<float>(1.0 / (1 << level));
    for (size_t i = 0; i < corners_.size(); ++i) {
      const size_t index = i * num_levels + level;
      Window& result = windows_[index];
      const cv::Point2f top_left = corners_[i] * scale - half_window;
      const cv::Point corner = WindowCorner(top_left);
      if (!InsideBorder(corner, window, image.size())) continue;
      const TensorSums sums = interpolate(
          values,
          dx,
          dy,
          corner,
          BilinearWeights(top_left.x - corner.x, top_left.y - corner.y),
          layout,
          values_.data() + index * values_per_window_);
      result.a11 = static_cast<float>(sums.a11) * kSumScale;
      result.a12 = static_cast<float>(sums.a12) * kSumScale;
      result.a22 = static_cast<float>(sums.a22) * kSumScale;
      const float det = result.a11 * result.a22 - result.a12 * result.a12;
      const float min_eigenvalue =
          (result.a22 + result.a11 -
           std::sqrt((result.a11 - result.a22) * (result.a11 - result.a22) +
                     4.f * result.a12 * result.a12)) /
          static_cast<float>(2 * window * window);
      result.usable =
          !(min_eigenvalue < options_.min_eigenvalue || det < FLT_EPSILON);
      if (result.usable) result.inverse_det = 1.f / det;
    }
  }
}

const int16_t* LucasKanadeTemplate::WindowValues(int corner, int level) const {
  return values_.data() +
         (static_cast<size_t>(corner) * (max_level_ + 1) + level) *
             values_per_window_;
}

void LucasKanadeTemplate::Track(const cv::Mat& frame,
                                std::vector<cv::Point2f>* tracked,
                                std::vector<uint8_t>* status,
                                LucasKanadeKernel kernel) const {
  VGGT_SLAM_CHECK(frame.size() == size_ && frame.type() == CV_8UC1,
                  "Lucas-Kanade: the frame must be 8-bit grey and of the "
                  "keyframe's size");
  const int window = options_.window_px;
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(
      frame, pyramid, cv::Size(window, window), max_level_, false);
  const Layout layout = LayoutOf(chunk_starts_, window);
  const MismatchSums mismatch = ChooseMismatchSums(kernel, layout.num_chunks);
  // OpenCV's clamping of the criteria; the update is compared squared.
  const int max_iterations = std::clamp(options_.max_iterations, 0, 100);
  const double epsilon = std::clamp(options_.epsilon, 0.0, 10.0);
  const double epsilon_squared = epsilon * epsilon;
  const cv::Point2f half_window = HalfWindow(window);

  tracked->assign(corners_.size(), cv::Point2f());
  status->assign(corners_.size(), 1);
  for (size_t i = 0; i < corners_.size(); ++i) {
    cv::Point2f next;
    for (int level = max_level_; level >= 0; --level) {
      const float scale = static_cast<float>(1.0 / (1 << level));
      next = level == max_level_ ? corners_[i] * scale : next * 2.f;
      const Window& tensor = windows_[i * (max_level_ + 1) + level];
      if (!tensor.usable) {
        if (level == 0) (*status)[i] = 0;
        continue;
      }
      const cv::Mat& image = pyramid[level];
      const int16_t* values = WindowValues(static_cast<int>(i), level);
      cv::Point2f top_left = next - half_window;
      cv::Point2f previous_delta;
      for (int iteration = 0; iteration < max_iterations; ++iteration) {
        const cv::Point corner = WindowCorner(top_left);
        if (!InsideBorder(corner, window, image.size())) {
          if (level == 0) (*status)[i] = 0;
          break;
        }
        int64_t sum1 = 0, sum2 = 0;
        mismatch(image.data + corner.y * static_cast<ptrdiff_t>(image.step) +
                     corner.x,
                 static_cast<ptrdiff_t>(image.step),
                 BilinearWeights(top_left.x - corner.x, top_left.y - corner.y),
                 values,
                 layout,
                 &sum1,
                 &sum2);
        const float b1 = static_cast<float>(sum1) * kSumScale;
        const float b2 = static_cast<float>(sum2) * kSumScale;
        const cv::Point2f delta(
            (tensor.a12 * b2 - tensor.a22 * b1) * tensor.inverse_det,
            (tensor.a12 * b1 - tensor.a11 * b2) * tensor.inverse_det);
        top_left += delta;
        next = top_left + half_window;
        if (delta.ddot(delta) <= epsilon_squared) break;
        // Oscillating between two positions: take the middle.
        if (iteration > 0 && std::abs(delta.x + previous_delta.x) < 0.01 &&
            std::abs(delta.y + previous_delta.y) < 0.01) {
          next -= delta * 0.5f;
          break;
        }
        previous_delta = delta;
      }
    }
    (*tracked)[i] = next;
  }
}

}  // namespace vggt_slam
