#include "vggt_slam/io/video.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <utility>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace fs = std::filesystem;

struct VideoReader::Decoder {
  cv::VideoCapture capture;
  cv::Mat current;  // frame index_, as OpenCV retrieves it (BGR)
  cv::Mat next;     // frame index_ + 1
};

namespace {

ImageU8 FromMat(const cv::Mat& mat) {
  ImageU8 image(mat.cols, mat.rows, mat.channels());
  const size_t row_bytes = static_cast<size_t>(mat.cols) * mat.channels();
  for (int row = 0; row < mat.rows; ++row) {
    std::memcpy(image.pixels.data() + row * row_bytes, mat.ptr(row), row_bytes);
  }
  return image;
}

cv::Mat Converted(bool has_frame, const cv::Mat& bgr, int code) {
  VGGT_SLAM_CHECK(has_frame,
                  "no current frame (before the first Read or after the last)");
  cv::Mat converted;
  cv::cvtColor(bgr, converted, code);
  return converted;
}

}  // namespace

VideoReader::VideoReader(const fs::path& path)
    : path_(path), decoder_(std::make_unique<Decoder>()) {
  if (!fs::is_regular_file(path)) {
    VGGT_SLAM_THROW_INPUT("--video_path " << path.string()
                                          << " is not a file; give a video "
                                             "file (mp4, avi, mov, mkv)");
  }
  // FFmpeg's own lines (a damaged frame's decoder errors) would stand beside
  // the one warning the caller prints; OpenCV reads this once, at its first
  // open. A level the user sets for debugging wins.
  [[maybe_unused]] static const bool quiet =
      ::setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0) == 0;
  // The FFmpeg backend only: the others (GStreamer, image sequences) would
  // read a pattern or pipeline description out of the file name.
  if (!decoder_->capture.open(path.string(), cv::CAP_FFMPEG)) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << " is not a video that OpenCV's FFmpeg backend "
                             "can open (mp4, avi, mov, mkv)");
  }
  const double fps = decoder_->capture.get(cv::CAP_PROP_FPS);
  fps_ = std::isfinite(fps) && fps > 0.0 ? fps : 0.0;
  const double count = decoder_->capture.get(cv::CAP_PROP_FRAME_COUNT);
  announced_frames_ =
      std::isfinite(count) && count > 0.0 ? static_cast<int>(count) : 0;
  has_next_ = DecodeNext();
  if (!has_next_) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << ": the first frame does not decode; the file is "
                             "corrupt or not a video");
  }
}

VideoReader::~VideoReader() = default;

bool VideoReader::DecodeNext() {
  cv::VideoCapture& capture = decoder_->capture;
  if (!capture.grab() || !capture.retrieve(decoder_->next) ||
      decoder_->next.type() != CV_8UC3) {
    return false;
  }
  const int next_index = index_ + 1;
  const double container_s = capture.get(cv::CAP_PROP_POS_MSEC) / 1000.0;
  if (std::isfinite(container_s) && container_s >= 0.0 &&
      (next_index == 0 || container_s > timestamp_s_)) {
    next_timestamp_s_ = container_s;
  } else {
    next_timestamp_s_ =
        fps_ > 0.0 ? next_index / fps_ : static_cast<double>(next_index);
  }
  return true;
}

bool VideoReader::Read() {
  has_current_ = false;
  if (!has_next_) return false;
  const double last_timestamp_s = timestamp_s_;
  std::swap(decoder_->current, decoder_->next);
  ++index_;
  timestamp_s_ = next_timestamp_s_;
  has_next_ = DecodeNext();
  if (!has_next_ && index_ + 1 < announced_frames_) {
    // Cut short: this frame may be the partly stored one (see the header).
    ended_early_ = true;
    --index_;
    timestamp_s_ = last_timestamp_s;
    return false;
  }
  has_current_ = true;
  return true;
}

ImageU8 VideoReader::Gray() const {
  return FromMat(
      Converted(has_current_, decoder_->current, cv::COLOR_BGR2GRAY));
}

ImageU8 VideoReader::Colour() const {
  return FromMat(Converted(has_current_, decoder_->current, cv::COLOR_BGR2RGB));
}

}  // namespace vggt_slam
