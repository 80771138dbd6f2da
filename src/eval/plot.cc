#include "vggt_slam/eval/plot.h"

#include <png.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {

// PNG through libpng rather than OpenCV's imgcodecs: imgcodecs drags in GDAL
// and ffmpeg, whose loading alone would cost `evaluate` ~0.15 s per start.
std::vector<uint8_t> EncodePng(const cv::Mat& bgr) {
  VGGT_SLAM_CHECK(bgr.type() == CV_8UC3 && bgr.isContinuous(),
                  "EncodePng expects a continuous 8-bit BGR image");
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  VGGT_SLAM_CHECK(png != nullptr, "libpng: cannot create a writer");
  png_infop info = png_create_info_struct(png);
  std::vector<uint8_t> encoded;
  // libpng reports errors by longjmp; nothing below owns resources that a
  // longjmp would leak except the vector, which outlives the jump target.
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    VGGT_SLAM_CHECK(false, "libpng: PNG encoding failed");
  }
  png_set_write_fn(
      png,
      &encoded,
      [](png_structp writer, png_bytep data, png_size_t length) {
        auto* out = static_cast<std::vector<uint8_t>*>(png_get_io_ptr(writer));
        out->insert(out->end(), data, data + length);
      },
      nullptr);
  png_set_IHDR(png,
               info,
               static_cast<png_uint_32>(bgr.cols),
               static_cast<png_uint_32>(bgr.rows),
               8,
               PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_bgr(png);
  std::vector<png_bytep> rows(static_cast<size_t>(bgr.rows));
  for (int y = 0; y < bgr.rows; ++y)
    rows[static_cast<size_t>(y)] = const_cast<png_bytep>(bgr.ptr<uint8_t>(y));
  png_set_rows(png, info, rows.data());
  png_write_png(png, info, PNG_TRANSFORM_IDENTITY, nullptr);
  png_destroy_write_struct(&png, &info);
  return encoded;
}

const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrid(228, 228, 228);
const cv::Scalar kFrame(110, 110, 110);
const cv::Scalar kText(40, 40, 40);
const cv::Scalar kGroundTruth(60, 60, 60);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

// Layout in pixels: room for tick labels left and below, for the title above
// and for the colour bar on the right.
constexpr int kMarginLeft = 110;
constexpr int kMarginRight = 200;
constexpr int kMarginTop = 90;
constexpr int kMarginBottom = 80;
constexpr int kColourBarWidth = 26;

// A 1, 2 or 5 times a power of ten, close to range / target_ticks.
double NiceStep(double range, double target_ticks) {
  const double raw = range / target_ticks;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double factor : {1.0, 2.0, 5.0}) {
    if (factor * power >= raw) return factor * power;
  }
  return 10.0 * power;
}

// Enough decimals to tell ticks `step` apart; values within half a step of 0
// print as 0 rather than "-0.0".
std::string FormatTick(double value, double step) {
  const int decimals =
      std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buffer[32];
  std::snprintf(buffer,
                sizeof(buffer),
                "%.*f",
                decimals,
                std::abs(value) < 0.5 * step ? 0.0 : value);
  return buffer;
}

void PutText(cv::Mat& image,
             const std::string& text,
             cv::Point origin,
             double scale,
             int thickness = 1,
             const cv::Scalar& colour = kText) {
  cv::putText(
      image, text, origin, kFont, scale, colour, thickness, cv::LINE_AA);
}

cv::Size TextSize(const std::string& text, double scale, int thickness = 1) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, thickness, &baseline);
}

// Text rotated by 90 degrees (reading bottom to top), centred at `centre`.
void PutVerticalText(cv::Mat& image,
                     const std::string& text,
                     cv::Point centre,
                     double scale) {
  const cv::Size size = TextSize(text, scale);
  cv::Mat patch(size.height + 10, size.width + 4, CV_8UC3, kWhite);
  PutText(patch, text, cv::Point(2, size.height + 3), scale);
  cv::Mat rotated;
  cv::rotate(patch, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const cv::Rect target(centre.x - rotated.cols / 2,
                        centre.y - rotated.rows / 2,
                        rotated.cols,
                        rotated.rows);
  if ((target & cv::Rect(0, 0, image.cols, image.rows)) == target) {
    rotated.copyTo(image(target));
  }
}

// Colour of `fraction` in [0, 1] on OpenCV's turbo map (blue = low error).
cv::Scalar ErrorColour(const cv::Mat& lut, double fraction) {
  const int index =
      std::clamp(static_cast<int>(std::lround(fraction * 255.0)), 0, 255);
  const cv::Vec3b colour = lut.at<cv::Vec3b>(index, 0);
  return cv::Scalar(colour[0], colour[1], colour[2]);
}

cv::Mat TurboLut() {
  cv::Mat gray(256, 1, CV_8UC1);
  for (int i = 0; i < 256; ++i)
    gray.at<uint8_t>(i, 0) = static_cast<uint8_t>(i);
  cv::Mat lut;
  cv::applyColorMap(gray, lut, cv::COLORMAP_TURBO);
  return lut;
}

// Maps world coordinates on two axes to pixels, equal scale on both.
struct View {
  std::array<int, 2> axes{0, 1};
  Eigen::Vector2d centre_m = Eigen::Vector2d::Zero();
  double px_per_m = 1.0;
  cv::Rect plot;

  cv::Point2d ToPixel(double a_m, double b_m) const {
    return {plot.x + plot.width / 2.0 + (a_m - centre_m[0]) * px_per_m,
            plot.y + plot.height / 2.0 - (b_m - centre_m[1]) * px_per_m};
  }
  cv::Point ToPixel(const Eigen::Vector3d& point) const {
    const cv::Point2d p = ToPixel(point[axes[0]], point[axes[1]]);
    // Sub-pixel coordinates with 4 fractional bits for smooth AA lines.
    return {static_cast<int>(std::lround(p.x * 16.0)),
            static_cast<int>(std::lround(p.y * 16.0))};
  }
  // The world interval shown along view axis `k` (0 horizontal, 1 vertical).
  std::pair<double, double> Visible(int k) const {
    const double half_px = (k == 0 ? plot.width : plot.height) / 2.0;
    return {centre_m[k] - half_px / px_per_m, centre_m[k] + half_px / px_per_m};
  }
};

View MakeView(const Eigen::Matrix3Xd& a,
              const Eigen::Matrix3Xd& b,
              const cv::Rect& plot) {
  const Eigen::Vector3d low =
      a.rowwise().minCoeff().cwiseMin(b.rowwise().minCoeff());
  const Eigen::Vector3d high =
      a.rowwise().maxCoeff().cwiseMax(b.rowwise().maxCoeff());
  const Eigen::Vector3d extent = high - low;
  // The two axes of largest extent, kept in x, y, z order.
  int dropped = 0;
  extent.minCoeff(&dropped);
  View view;
  view.plot = plot;
  view.axes = dropped == 0   ? std::array<int, 2>{1, 2}
              : dropped == 1 ? std::array<int, 2>{0, 2}
                             : std::array<int, 2>{0, 1};
  const double span_a = std::max(extent[view.axes[0]], 1e-9);
  const double span_b = std::max(extent[view.axes[1]], 1e-9);
  constexpr double kFill = 0.92;  // leave a little air around the data
  view.px_per_m = kFill * std::min(plot.width / span_a, plot.height / span_b);
  const Eigen::Vector3d mid = 0.5 * (low + high);
  view.centre_m = Eigen::Vector2d(mid[view.axes[0]], mid[view.axes[1]]);
  return view;
}

void DrawGridAndTicks(cv::Mat& image, const View& view) {
  const char* kAxisNames[] = {"x", "y", "z"};
  const auto [a_low, a_high] = view.Visible(0);
  const auto [b_low, b_high] = view.Visible(1);
  // One step for both axes, so grid cells are square like the metric.
  const double step = NiceStep(std::max(a_high - a_low, b_high - b_low), 8.0);
  const cv::Rect& plot = view.plot;
  for (double a = std::ceil(a_low / step) * step; a <= a_high; a += step) {
    const int x = static_cast<int>(std::lround(view.ToPixel(a, 0.0).x));
    cv::line(image, {x, plot.y}, {x, plot.y + plot.height}, kGrid, 1);
    cv::line(image,
             {x, plot.y + plot.height},
             {x, plot.y + plot.height + 6},
             kFrame,
             1);
    const std::string label = FormatTick(a, step);
    const cv::Size size = TextSize(label, 0.5);
    PutText(image, label, {x - size.width / 2, plot.y + plot.height + 24}, 0.5);
  }
  for (double b = std::ceil(b_low / step) * step; b <= b_high; b += step) {
    const int y = static_cast<int>(std::lround(view.ToPixel(0.0, b).y));
    cv::line(image, {plot.x, y}, {plot.x + plot.width, y}, kGrid, 1);
    cv::line(image, {plot.x - 6, y}, {plot.x, y}, kFrame, 1);
    const std::string label = FormatTick(b, step);
    const cv::Size size = TextSize(label, 0.5);
    PutText(image, label, {plot.x - 10 - size.width, y + size.height / 2}, 0.5);
  }
  cv::rectangle(image, plot, kFrame, 1);
  const std::string horizontal = std::string(kAxisNames[view.axes[0]]) + " (m)";
  const cv::Size size = TextSize(horizontal, 0.6);
  PutText(image,
          horizontal,
          {plot.x + plot.width / 2 - size.width / 2, plot.y + plot.height + 56},
          0.6);
  PutVerticalText(image,
                  std::string(kAxisNames[view.axes[1]]) + " (m)",
                  {plot.x - 82, plot.y + plot.height / 2},
                  0.6);
}

void DrawColourBar(cv::Mat& image,
                   const cv::Mat& lut,
                   const cv::Rect& plot,
                   double low_m,
                   double high_m) {
  const cv::Rect bar(
      plot.x + plot.width + 40, plot.y + 20, kColourBarWidth, plot.height - 40);
  for (int row = 0; row < bar.height; ++row) {
    const double fraction = 1.0 - static_cast<double>(row) / (bar.height - 1);
    cv::line(image,
             {bar.x, bar.y + row},
             {bar.x + bar.width - 1, bar.y + row},
             ErrorColour(lut, fraction),
             1);
  }
  cv::rectangle(image, bar, kFrame, 1);
  PutText(image, "APE (m)", {bar.x - 10, bar.y - 12}, 0.55);
  const double range = std::max(high_m - low_m, 1e-12);
  const double step = NiceStep(range, 5.0);
  for (double value = std::ceil(low_m / step) * step;
       value <= high_m + 1e-12 * step;
       value += step) {
    const int y =
        bar.y + static_cast<int>(std::lround((1.0 - (value - low_m) / range) *
                                             (bar.height - 1)));
    cv::line(
        image, {bar.x + bar.width, y}, {bar.x + bar.width + 5, y}, kFrame, 1);
    PutText(
        image, FormatTick(value, step), {bar.x + bar.width + 9, y + 5}, 0.45);
  }
}

void DrawLegend(cv::Mat& image, const cv::Mat& lut, const cv::Rect& plot) {
  const std::string gt_label = "ground truth";
  const std::string est_label = "estimate, colour = APE";
  const int width = 70 + std::max(TextSize(gt_label, 0.5).width,
                                  TextSize(est_label, 0.5).width);
  const cv::Rect box(plot.x + 12, plot.y + 12, width, 58);
  image(box).setTo(kWhite);
  cv::rectangle(image, box, kFrame, 1);
  const int x0 = box.x + 10;
  cv::line(image,
           {x0, box.y + 18},
           {x0 + 40, box.y + 18},
           kGroundTruth,
           1,
           cv::LINE_AA);
  PutText(image, gt_label, {x0 + 52, box.y + 23}, 0.5);
  for (int k = 0; k < 40; ++k) {
    cv::line(image,
             {x0 + k, box.y + 40},
             {x0 + k + 1, box.y + 40},
             ErrorColour(lut, k / 39.0),
             3);
  }
  PutText(image, est_label, {x0 + 52, box.y + 45}, 0.5);
}

// connected[k]: draw the segment from pair k-1 to pair k. Gaps in time much
// longer than the usual spacing (tracking lost, unmatched stretches) are left
// open rather than drawn as straight jumps.
std::vector<bool> ConnectedSegments(const std::vector<double>& timestamps_s) {
  std::vector<bool> connected(timestamps_s.size(), true);
  if (timestamps_s.size() < 3) return connected;
  std::vector<double> steps;
  for (size_t k = 1; k < timestamps_s.size(); ++k) {
    steps.push_back(std::abs(timestamps_s[k] - timestamps_s[k - 1]));
  }
  std::vector<double> sorted = steps;
  std::nth_element(
      sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  constexpr double kGapFactor = 10.0;
  const double limit = kGapFactor * sorted[sorted.size() / 2];
  for (size_t k = 1; k < timestamps_s.size(); ++k) {
    connected[k] = steps[k - 1] <= limit;
  }
  return connected;
}

std::string AlignmentLabel(TrajectoryAlignment method) {
  switch (method) {
    case TrajectoryAlignment::kSim3:
      return "Sim(3) alignment";
    case TrajectoryAlignment::kSe3:
      return "SE(3) alignment";
    case TrajectoryAlignment::kNone:
      return "no alignment";
  }
  VGGT_SLAM_CHECK(false, "unhandled alignment method");
}

}  // namespace

void WriteTrajectoryPlot(const std::filesystem::path& path,
                         const EvaluationResult& result,
                         const EvaluationOptions& options,
                         const TrajectoryPlotOptions& plot_options) {
  VGGT_SLAM_CHECK(
      result.ate_errors_m.size() ==
              static_cast<size_t>(result.groundtruth_positions.cols()) &&
          result.groundtruth_positions.cols() ==
              result.aligned_estimate_positions.cols(),
      "evaluation result without per-pair positions");
  cv::Mat image(plot_options.height_px, plot_options.width_px, CV_8UC3, kWhite);
  const cv::Rect plot(kMarginLeft,
                      kMarginTop,
                      plot_options.width_px - kMarginLeft - kMarginRight,
                      plot_options.height_px - kMarginTop - kMarginBottom);
  const View view = MakeView(
      result.groundtruth_positions, result.aligned_estimate_positions, plot);
  DrawGridAndTicks(image, view);

  constexpr int kShift = 4;  // ToPixel's fractional bits
  const Eigen::Matrix3Xd& groundtruth = result.groundtruth_positions;
  const Eigen::Matrix3Xd& estimate = result.aligned_estimate_positions;
  const std::vector<bool> connected = ConnectedSegments(result.timestamps_s);
  const cv::Mat lut = TurboLut();
  const double low_m = result.ate_m.min;
  const double range_m = std::max(result.ate_m.max - result.ate_m.min, 1e-12);
  // The estimate first and thick, the ground truth on top and thin, so that
  // both stay visible where they overlap.
  for (Eigen::Index k = 1; k < estimate.cols(); ++k) {
    if (!connected[k]) continue;
    const double error_m =
        0.5 * (result.ate_errors_m[k - 1] + result.ate_errors_m[k]);
    cv::line(image,
             view.ToPixel(estimate.col(k - 1)),
             view.ToPixel(estimate.col(k)),
             ErrorColour(lut, (error_m - low_m) / range_m),
             3,
             cv::LINE_AA,
             kShift);
  }
  for (Eigen::Index k = 1; k < groundtruth.cols(); ++k) {
    if (!connected[k]) continue;
    cv::line(image,
             view.ToPixel(groundtruth.col(k - 1)),
             view.ToPixel(groundtruth.col(k)),
             kGroundTruth,
             1,
             cv::LINE_AA,
             kShift);
  }
  // Mark where both start.
  cv::circle(image,
             view.ToPixel(groundtruth.col(0)),
             6 << kShift,
             kGroundTruth,
             2,
             cv::LINE_AA,
             kShift);
  DrawColourBar(image, lut, plot, result.ate_m.min, result.ate_m.max);
  DrawLegend(image, lut, plot);

  char title[128];
  std::snprintf(title, sizeof(title), "ATE RMSE %.6f m", result.ate_m.rmse);
  PutText(image, title, {plot.x, 40}, 0.9, 2, kBlack);
  const std::string subtitle = AlignmentLabel(options.alignment) + ", " +
                               std::to_string(result.ate_m.count) +
                               " pairs (circle: start)";
  PutText(image, subtitle, {plot.x, 70}, 0.55);

  const std::vector<uint8_t> png = EncodePng(image);
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        out.write(reinterpret_cast<const char*>(png.data()),
                  static_cast<std::streamsize>(png.size()));
      },
      /*binary=*/true);
}

}  // namespace vggt_slam
