// Sequential decoding of a video file (mp4, avi, mov, mkv: whatever OpenCV's
// FFmpeg backend opens) into plain 8-bit frames (vggt_slam/util/image.h).
#pragma once

#include <filesystem>
#include <memory>

#include "vggt_slam/util/image.h"

namespace vggt_slam {

// Reads a video front to back, one frame at a time. Frames are numbered from
// 0 in presentation order. A frame that cannot be decoded ends the video:
// ended_early() then tells a truncated or corrupt file from a complete one.
//
// A file cut inside a frame still decodes that frame, its missing part
// filled in by the decoder. So each frame is handed out only once the next
// one has decoded: when the video then ends before the frame count it
// announced, the last decoded frame is dropped as well. For intra-only
// codecs (MJPEG) everything handed out is then exactly what the complete
// file decodes to; for inter-coded video (H.264) the frames just before a
// cut may still carry the decoder's concealment.
//
//   VideoReader video(path);
//   while (video.Read()) Use(video.index(), video.timestamp_s(), video.Gray());
class VideoReader {
 public:
  // Opens `path` and decodes its first frame. Throws InputError naming the
  // file when it is missing, is not a video, or its first frame does not
  // decode.
  explicit VideoReader(const std::filesystem::path& path);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // The container's frame rate; 0 when it gives none.
  double fps() const { return fps_; }
  // The container's frame count (or its duration times fps); 0 when it
  // gives neither.
  int announced_frames() const { return announced_frames_; }

  // Makes the next frame current (the first call: frame 0); false at the
  // end of the video or of its decodable part, and then on every later call.
  bool Read();

  // The current frame (after a Read that returned true; after a false one,
  // the last frame handed out, if any).
  int index() const { return index_; }
  // Its presentation time in seconds: the container's timestamp, or
  // index / fps when the container gives none that increases (index when it
  // has no frame rate either).
  double timestamp_s() const { return timestamp_s_; }
  // Its pixels: 1-channel grey (OpenCV's BGR2GRAY, the BT.601 weights of
  // io/image.h ToGray), or 3-channel RGB. Throw InternalError before the
  // first Read or after a false one.
  ImageU8 Gray() const;
  ImageU8 Colour() const;

  // After Read returned false: whether the video stopped before the frame
  // count it announced (a truncated or corrupt file); index() + 1 is then
  // the first frame not handed out.
  bool ended_early() const { return ended_early_; }

 private:
  // Decodes the frame after `next_` into `next_`; false when none decodes.
  bool DecodeNext();

  struct Decoder;
  std::filesystem::path path_;
  std::unique_ptr<Decoder> decoder_;
  double fps_ = 0.0;
  int announced_frames_ = 0;
  int index_ = -1;
  double timestamp_s_ = 0.0;
  bool has_next_ = false;  // the decoder holds frame index_ + 1
  double next_timestamp_s_ = 0.0;
  bool has_current_ = false;
  bool ended_early_ = false;
};

}  // namespace vggt_slam
