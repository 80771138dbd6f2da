#include "frame_source.h"

#include <algorithm>
#include <cstdio>
#include <set>
#include <sstream>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/video.h"
#include "vggt_slam/pipeline/model_files.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace fs = std::filesystem;
namespace {

class ImageListSource : public FrameSource {
 public:
  explicit ImageListSource(const ReconstructOptions& options)
      : input_(ListInputImages(options.image_path, options.input)) {}

  std::string Describe() const override {
    return std::to_string(input_.images.size()) + " images in " +
           input_.folder.string() + (input_.from_rgb_txt ? " (rgb.txt)" : "") +
           (input_.num_non_images > 0
                ? ", " + std::to_string(input_.num_non_images) +
                      " other files skipped"
                : "");
  }

  int num_expected() const override {
    return static_cast<int>(input_.images.size());
  }

  std::vector<std::string> FingerprintNames() const override {
    std::vector<std::string> names;
    for (const InputImage& image : input_.images) names.push_back(image.name);
    return names;
  }

  void Summarize(ReconstructResult* result) const override {
    result->num_listed = input_.num_listed;
    result->num_images = num_expected();
    result->num_non_images = input_.num_non_images;
  }

  std::optional<InputImage> CachedFrame(
      int input_index, const FramePrediction& cached) const override {
    if (input_index < 0 || input_index >= num_expected() ||
        input_.images[input_index].name != cached.image_name) {
      return std::nullopt;
    }
    return input_.images[input_index];
  }

  void Start(int first_input) override { next_ = first_input; }

  bool Next(SourceFrame* frame) override {
    if (next_ >= num_expected()) return false;
    const InputImage& image = input_.images[next_];
    frame->input_index = next_++;
    frame->name = image.name;
    frame->path = image.path;
    frame->timestamp_s = image.timestamp_s;
    frame->decoded = false;
    frame->gray = ImageU8();
    frame->error.clear();
    return true;
  }

  void Decode(SourceFrame* frame) const override {
    if (frame->decoded) return;
    try {
      frame->gray = ReadGrayImage(frame->path);
    } catch (const InputError& error) {
      frame->gray = ImageU8();
      frame->error = error.what();
    }
    frame->decoded = true;
  }

  ImageU8 Colour(const SourceFrame& frame) const override {
    return ReadImage(frame.path);
  }

  fs::path ImageFile(const SourceFrame& frame) override { return frame.path; }

 private:
  ImageInputList input_;
  int next_ = 0;
};

class VideoSource : public FrameSource {
 public:
  explicit VideoSource(const ReconstructOptions& options)
      : reader_(options.video_path),
        stride_(options.input.video_fps_stride),
        max_count_(options.input.max_image_count),
        frames_dir_(options.output_path / "frames") {}

  std::string Describe() const override {
    std::ostringstream text;
    text << "video " << reader_.path().string() << " ("
         << (reader_.announced_frames() > 0
                 ? std::to_string(reader_.announced_frames())
                 : std::string("an unknown number of"))
         << " frames, " << FormatFixed(reader_.fps(), 3) << " fps";
    if (stride_ > 1) text << ", stride " << stride_;
    text << ")";
    return text.str();
  }

  int num_expected() const override {
    const int announced = (reader_.announced_frames() + stride_ - 1) / stride_;
    return max_count_ > 0 ? std::min(announced, max_count_) : announced;
  }

  // By content: a resumed run must read the same frames, wherever the file
  // lies now.
  std::vector<std::string> FingerprintNames() const override {
    return {"video " + std::to_string(fs::file_size(reader_.path())) +
            " bytes, sha256 " + Sha256OfFile(reader_.path())};
  }

  void Summarize(ReconstructResult* result) const override {
    result->num_listed = reader_.index() + 1;
    result->num_images = num_kept_;
    result->num_non_images = 0;
    VideoSummary& video = result->video;
    video.path = reader_.path();
    video.fps = reader_.fps();
    video.announced_frames = reader_.announced_frames();
    video.frames_decoded = reader_.index() + 1;
    video.ended_early = reader_.ended_early();
    video.last_good_frame = reader_.index();
    video.last_good_timestamp_s = reader_.timestamp_s();
    video.warning.clear();
    if (video.ended_early) {
      std::ostringstream text;
      text << reader_.path().string() << " ends early: frame "
           << reader_.index() + 1 << " of the " << reader_.announced_frames()
           << " it announces is unreadable; used frames 0-" << reader_.index()
           << " (the last good one at " << FormatFixed(reader_.timestamp_s(), 3)
           << " s)";
      video.warning = text.str();
    }
  }

  std::optional<InputImage> CachedFrame(
      int input_index, const FramePrediction& cached) const override {
    InputImage image;
    image.name = VideoFrameName(input_index * stride_);
    if (input_index < 0 || image.name != cached.image_name) {
      return std::nullopt;
    }
    image.path = frames_dir_ / image.name;
    image.timestamp_s = cached.timestamp_s;
    if (!fs::is_regular_file(image.path)) {
      VGGT_SLAM_THROW_INPUT("cannot resume: the cached keyframe "
                            << image.path.string()
                            << " is missing; start over with --overwrite 1");
    }
    return image;
  }

  void Start(int first_input) override {
    first_video_index_ = first_input * stride_;
    num_kept_ = first_input;
    // Frames of an earlier run in this folder are not this run's.
    std::error_code error;
    if (first_input == 0) fs::remove_all(frames_dir_, error);
    if (error) {
      VGGT_SLAM_THROW_INPUT("cannot remove the old frames "
                            << frames_dir_.string() << ": " << error.message());
    }
  }

  bool Next(SourceFrame* frame) override {
    if (max_count_ > 0 && num_kept_ >= max_count_) return false;
    // A resumed run decodes its way to the last cached keyframe: the
    // reader's one-frame look-ahead needs every frame retrieved.
    do {
      if (!reader_.Read()) return false;
    } while (reader_.index() < first_video_index_ ||
             reader_.index() % stride_ != 0);
    frame->input_index = num_kept_++;
    frame->name = VideoFrameName(reader_.index());
    frame->path = reader_.path();
    frame->timestamp_s = reader_.timestamp_s();
    frame->decoded = true;
    frame->gray = reader_.Gray();
    frame->error.clear();
    // Frames are decided on after later ones are read: the pixels travel
    // with the frame.
    frame->colour = reader_.Colour();
    return true;
  }

  void Decode(SourceFrame*) const override {}

  ImageU8 Colour(const SourceFrame& frame) const override {
    return frame.colour;
  }

  fs::path ImageFile(const SourceFrame& frame) override {
    const fs::path path = frames_dir_ / frame.name;
    if (written_.insert(frame.input_index).second) {
      CreateWritableDirectory(frames_dir_);
      WriteImage(path, frame.colour);
    }
    return path;
  }

 private:
  VideoReader reader_;
  int stride_;
  int max_count_;
  fs::path frames_dir_;
  int first_video_index_ = 0;
  int num_kept_ = 0;
  std::set<int> written_;  // input frames written under frames_dir_
};

}  // namespace

std::unique_ptr<FrameSource> OpenFrameSource(
    const ReconstructOptions& options) {
  if (!options.video_path.empty()) {
    return std::make_unique<VideoSource>(options);
  }
  return std::make_unique<ImageListSource>(options);
}

const fs::path& InputPath(const ReconstructOptions& options) {
  return options.video_path.empty() ? options.image_path : options.video_path;
}

std::string VideoFrameName(int video_index) {
  char name[32];
  std::snprintf(name, sizeof(name), "frame_%06d.png", video_index);
  return name;
}

}  // namespace vggt_slam
