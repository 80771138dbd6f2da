// Where a reconstruct run's frames come from: the image list of
// --image_path (image_input.h) or the video of --video_path (io/video.h).
// The pipeline asks for the next frame in grey, and for colour and an image
// file only when the frame becomes a keyframe: a listed image is that file;
// a video frame is written once, as OUT/frames/frame_NNNNNN.png, so that
// loop verification, the export and the MVS workspace read ordinary files.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vggt_slam/frontend/submap.h"
#include "vggt_slam/pipeline/image_input.h"
#include "vggt_slam/pipeline/reconstruct.h"
#include "vggt_slam/util/image.h"

namespace vggt_slam {

// One input frame. Next() fills in where it comes from; the grey pixels are
// there after Decode().
struct SourceFrame {
  int input_index = -1;  // position in the input, after the stride
  std::string name;      // the image's name; a video frame's frame_NNNNNN.png
  std::filesystem::path path;  // the image file, or the video (for messages)
  double timestamp_s = 0.0;
  bool decoded = false;
  ImageU8 gray;       // empty when `error` is set
  std::string error;  // why an image file does not decode (it is skipped)
  ImageU8 colour;     // a video frame's decoded pixels (kept for keyframes)
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;

  // What the log says about the input, e.g. "12 images in FOLDER (rgb.txt)".
  virtual std::string Describe() const = 0;
  // Frames the run expects to read (the progress bar's total).
  virtual int num_expected() const = 0;
  // What identifies the input in the resume fingerprint (cache.h).
  virtual std::vector<std::string> FingerprintNames() const = 0;
  // Counts and, for a video, its summary, as read so far (report.json).
  virtual void Summarize(ReconstructResult* result) const = 0;

  // The input frame `input_index` that the cache holds as `cached`, with the
  // image file it was read from; nullopt when this input has no such frame
  // (the cache was made from another input). Throws InputError when a video
  // frame's file under OUT/frames/ is missing.
  virtual std::optional<InputImage> CachedFrame(
      int input_index, const FramePrediction& cached) const = 0;

  // Starts reading at input frame `first_input` (0, or the last cached
  // keyframe of a resumed run).
  virtual void Start(int first_input) = 0;
  // The next frame; false after the last. A video that ends early ends
  // here (Summarize reports it). A video frame comes decoded; an image file
  // is decoded by Decode, so that several can be decoded at once.
  virtual bool Next(SourceFrame* frame) = 0;
  // Decodes a frame of Next in grey, unless it is already: `error` tells
  // why an image file does not decode. Safe to call from several threads
  // at once, on distinct frames.
  virtual void Decode(SourceFrame* frame) const = 0;
  // A frame of Next in colour (decoded again from an image file; a video
  // frame's decoded pixels) and as an image file (a video frame is written
  // under OUT/frames/ on the first call).
  virtual ImageU8 Colour(const SourceFrame& frame) const = 0;
  virtual std::filesystem::path ImageFile(const SourceFrame& frame) = 0;
};

// The source --image_path or --video_path of `options` names. Throws
// InputError as ListInputImages or VideoReader do.
std::unique_ptr<FrameSource> OpenFrameSource(const ReconstructOptions& options);

// The --video_path of `options`, or else its --image_path (for messages).
const std::filesystem::path& InputPath(const ReconstructOptions& options);

// "frame_000123.png": a video frame's name, from its index in the video.
std::string VideoFrameName(int video_index);

}  // namespace vggt_slam
