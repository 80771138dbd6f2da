// Pyramidal Lucas-Kanade tracking of a keyframe's corners into later frames,
// with the keyframe's side computed once (internal to frontend; keyframes.h
// is the interface).
//
// Written by hand rather than calling cv::calcOpticalFlowPyrLK for every
// frame because that function recomputes everything about the keyframe (its
// windows, gradients and structure tensors) on every call, and its 128-bit
// inner loop handles the last columns of a 21-px window one pixel at a time;
// together ~2.5x the work per frame (issue 16). The arithmetic is OpenCV's:
// the same pyramid, Scharr gradients, 14-bit fixed-point bilinear weights,
// 1/32-level window values, iteration and stopping rules. Only the sums
// differ, and for the better: they are exact integers where OpenCV adds
// float conversions in an order set by its vector width, so the tracks
// agree with OpenCV's to float rounding and are the same on every CPU.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>
#include <vector>

namespace vggt_slam {

struct LucasKanadeOptions {
  int window_px = 21;            // square window, >= 8
  int max_level = 3;             // OpenCV's maxLevel
  int max_iterations = 30;       // per level
  double epsilon = 0.01;         // stop when the update is at most this, px
  float min_eigenvalue = 1e-4f;  // OpenCV's minEigThreshold (its default)
};

// Which implementation of the integer kernels runs; they give identical
// results (the sums are exact), so this matters only for speed and tests.
// kFastest is AVX2 where the CPU has it and the window is at most 128 px.
enum class LucasKanadeKernel { kFastest, kPortable };

// The keyframe's side: for every pyramid level and corner, the bilinearly
// interpolated window, its gradients and their inverted structure tensor.
// Immutable once built; Track may run on several threads at once.
class LucasKanadeTemplate {
 public:
  // `keyframe`: 8-bit grey. Throws InputError when it is not, or when
  // options.window_px < 8. Memory: 6 * window_px * ceil(window_px / 8) * 8
  // bytes per corner and level (12 MB for 1000 corners, 4 levels, 21 px).
  LucasKanadeTemplate(const cv::Mat& keyframe,
                      const std::vector<cv::Point2f>& corners,
                      const LucasKanadeOptions& options,
                      LucasKanadeKernel kernel = LucasKanadeKernel::kFastest);

  // Tracks every corner into `frame` (8-bit grey, the keyframe's size: the
  // caller checks; a mismatch is an internal error).
  // tracked[i] is where corner i moved; status[i] is 0 where OpenCV would
  // report it lost (window off the image or too little texture).
  void Track(const cv::Mat& frame,
             std::vector<cv::Point2f>* tracked,
             std::vector<uint8_t>* status,
             LucasKanadeKernel kernel = LucasKanadeKernel::kFastest) const;

  const std::vector<cv::Point2f>& corners() const { return corners_; }
  cv::Size size() const { return size_; }
  // The pyramid's levels below the finest (<= options.max_level: fewer
  // when the image is small).
  int max_level() const { return max_level_; }

  // Whether kFastest uses the AVX2 kernels on this CPU.
  static bool HasFastKernels();

 private:
  // Per level and corner: whether the keyframe's window is usable (inside
  // the bordered image, enough texture) and the tensor's entries.
  struct Window {
    bool usable = false;
    float a11 = 0.f, a12 = 0.f, a22 = 0.f, inverse_det = 0.f;
  };

  const int16_t* WindowValues(int corner, int level) const;

  LucasKanadeOptions options_;
  cv::Size size_;
  int max_level_ = 0;
  // Column layout of one window row: 8-px chunks, the last one ending at
  // the window's edge (overlapping the one before; its repeated columns
  // carry zero gradients so that every column counts once).
  std::vector<int> chunk_starts_;
  size_t values_per_window_ = 0;  // int16 per corner and level
  std::vector<cv::Point2f> corners_;
  std::vector<Window> windows_;  // [corner][level]
  // [corner][level][row][value, d/dx, d/dy][padded column], in 1/32 grey
  // levels and OpenCV's Scharr units.
  std::vector<int16_t> values_;
};

}  // namespace vggt_slam
