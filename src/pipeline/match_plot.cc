#include "vggt_slam/pipeline/match_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "vggt_slam/io/image.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {
namespace {

constexpr int kMargin = 16;     // pixels around and between the panels
constexpr int kTitle = 56;      // title band height
constexpr int kBar = 18;        // colour bar height
constexpr int kBarLabels = 30;  // below the bar
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kBlack(0, 0, 0);

// Frame f of the batch as an 8-bit BGR image.
cv::Mat FrameBgr(const ImageBatch& pair, int f) {
  cv::Mat image(pair.height, pair.width, CV_8UC3);
  const size_t plane = static_cast<size_t>(pair.height) * pair.width;
  const float* pixels = pair.pixels.data() + f * pair.FrameSize();
  for (int y = 0; y < pair.height; ++y) {
    for (int x = 0; x < pair.width; ++x) {
      const size_t i = static_cast<size_t>(y) * pair.width + x;
      cv::Vec3b& out = image.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) {
        const float value = std::clamp(pixels[c * plane + i], 0.0f, 1.0f);
        out[2 - c] = static_cast<uint8_t>(std::lround(value * 255.0f));
      }
    }
  }
  return image;
}

cv::Mat TurboLut() {
  cv::Mat gray(256, 1, CV_8UC1);
  for (int i = 0; i < 256; ++i)
    gray.at<uint8_t>(i, 0) = static_cast<uint8_t>(i);
  cv::Mat lut;
  cv::applyColorMap(gray, lut, cv::COLORMAP_TURBO);
  return lut;
}

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.4g", value);
  return text;
}

}  // namespace

bool MatchPlotOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(patch_size >= 1, patch_size, ">= 1");
  VGGT_SLAM_CHECK_OPTION(overlay_opacity >= 0.0 && overlay_opacity <= 1.0,
                         overlay_opacity,
                         "in [0, 1]");
  return true;
}

void WriteMatchPlot(const std::filesystem::path& path,
                    const ImageBatch& pair,
                    const MatchScore& score,
                    int patch_start,
                    const MatchPlotOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("match plot: " << why);
  if (pair.num_images != 2 || pair.height % options.patch_size != 0 ||
      pair.width % options.patch_size != 0 ||
      pair.pixels.size() != 2 * pair.FrameSize()) {
    VGGT_SLAM_THROW_INPUT("match plot " << path.string()
                                        << ": needs 2 frames on a grid of "
                                        << options.patch_size << " px");
  }
  const int rows = pair.height / options.patch_size;
  const int cols = pair.width / options.patch_size;
  const size_t patches = static_cast<size_t>(rows) * cols;
  // Released: image 2's queries (specials first); paper: image 1's keys.
  const bool released = !score.ratio.empty();
  std::vector<double> map;
  if (released &&
      score.ratio.size() == static_cast<size_t>(patch_start) + patches) {
    map.assign(score.ratio.begin() + patch_start, score.ratio.end());
  } else if (!released && score.gamma.size() == patches) {
    map = score.gamma;
  } else {
    VGGT_SLAM_THROW_INPUT(
        "match plot " << path.string() << ": "
                      << (released ? score.ratio.size() : score.gamma.size())
                      << " values do not fit a " << cols << "x" << rows
                      << " token grid");
  }
  const int overlaid = released ? 1 : 0;
  const auto [lowest, highest] = std::minmax_element(map.begin(), map.end());
  const double low = *lowest, high = *highest;
  const double span = high > low ? high - low : 1.0;
  const cv::Mat lut = TurboLut();
  cv::Mat grid(rows, cols, CV_8UC3);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double fraction =
          (map[static_cast<size_t>(r) * cols + c] - low) / span;
      grid.at<cv::Vec3b>(r, c) = lut.at<cv::Vec3b>(
          std::clamp(static_cast<int>(std::lround(fraction * 255.0)), 0, 255),
          0);
    }
  }
  cv::Mat colours;
  cv::resize(grid,
             colours,
             cv::Size(pair.width, pair.height),
             0,
             0,
             cv::INTER_NEAREST);

  const int width = 3 * kMargin + 2 * pair.width;
  const int height = kTitle + pair.height + kMargin + kBar + kBarLabels;
  cv::Mat canvas(height, width, CV_8UC3, kWhite);
  for (int f = 0; f < 2; ++f) {
    cv::Mat frame = FrameBgr(pair, f);
    if (f == overlaid) {
      cv::addWeighted(colours,
                      options.overlay_opacity,
                      frame,
                      1.0 - options.overlay_opacity,
                      0.0,
                      frame);
    }
    frame.copyTo(canvas(cv::Rect(kMargin + f * (pair.width + kMargin),
                                 kTitle,
                                 pair.width,
                                 pair.height)));
  }
  const bool accept = score.alpha >= options.match_threshold;
  const std::string title =
      "alpha " + Number(score.alpha) + (accept ? " >= " : " < ") +
      Number(options.match_threshold) + ": " + (accept ? "accept" : "reject");
  cv::putText(canvas,
              title,
              cv::Point(kMargin, 26),
              cv::FONT_HERSHEY_SIMPLEX,
              0.7,
              accept ? cv::Scalar(0, 140, 0) : cv::Scalar(0, 0, 200),
              2,
              cv::LINE_AA);
  const std::string subtitle =
      std::string("query (left) | retrieved (right); ") +
      (released ? "released formula: ratio per image-2 query"
                : "paper formula: gamma per image-1 key");
  cv::putText(canvas,
              subtitle,
              cv::Point(kMargin, 48),
              cv::FONT_HERSHEY_SIMPLEX,
              0.45,
              kBlack,
              1,
              cv::LINE_AA);
  // Colour bar under the overlaid frame, low on the left.
  const int bar_x = kMargin + overlaid * (pair.width + kMargin);
  const int bar_y = kTitle + pair.height + kMargin;
  for (int x = 0; x < pair.width; ++x) {
    const int index = pair.width > 1 ? x * 255 / (pair.width - 1) : 0;
    const cv::Vec3b c = lut.at<cv::Vec3b>(index, 0);
    cv::line(canvas,
             cv::Point(bar_x + x, bar_y),
             cv::Point(bar_x + x, bar_y + kBar - 1),
             cv::Scalar(c[0], c[1], c[2]));
  }
  cv::rectangle(canvas, cv::Rect(bar_x, bar_y, pair.width, kBar), kBlack, 1);
  cv::putText(canvas,
              Number(low),
              cv::Point(bar_x, bar_y + kBar + 20),
              cv::FONT_HERSHEY_SIMPLEX,
              0.45,
              kBlack,
              1,
              cv::LINE_AA);
  int baseline = 0;
  const cv::Size size = cv::getTextSize(
      Number(high), cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline);
  cv::putText(canvas,
              Number(high),
              cv::Point(bar_x + pair.width - size.width, bar_y + kBar + 20),
              cv::FONT_HERSHEY_SIMPLEX,
              0.45,
              kBlack,
              1,
              cv::LINE_AA);

  ImageU8 out(width, height, 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const cv::Vec3b& bgr = canvas.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) out.at(x, y, c) = bgr[2 - c];
    }
  }
  WriteImage(path, out);
}

}  // namespace vggt_slam
