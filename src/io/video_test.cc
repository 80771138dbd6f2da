// VideoReader on small videos that ffmpeg makes from 7-Scenes frames at test
// time (none is committed). Every test is skipped when ffmpeg is missing.
#include "vggt_slam/io/video.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <vector>

#include "vggt_slam/io/image.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

constexpr int kFrames = testing::kSmallVideoFrames;
constexpr double kFps = testing::kSmallVideoFps;

struct Frame {
  int index;
  double timestamp_s;
  ImageU8 gray;
  ImageU8 colour;
};

std::vector<Frame> ReadAll(VideoReader& video) {
  std::vector<Frame> frames;
  while (video.Read()) {
    frames.push_back(
        {video.index(), video.timestamp_s(), video.Gray(), video.Colour()});
  }
  return frames;
}

TEST(VideoReaderTest, ReadsEveryFrameWithItsTimestamp) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  VideoReader video(testing::SmallSevenScenesVideo());
  EXPECT_DOUBLE_EQ(video.fps(), kFps);
  EXPECT_EQ(video.announced_frames(), kFrames);
  const std::vector<Frame> frames = ReadAll(video);
  ASSERT_EQ(static_cast<int>(frames.size()), kFrames);
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(frames[i].index, i);
    EXPECT_NEAR(frames[i].timestamp_s, i / kFps, 1e-3) << i;
  }
  EXPECT_FALSE(video.ended_early());
  // The end stays the end.
  EXPECT_FALSE(video.Read());
  EXPECT_EQ(video.index(), kFrames - 1);
}

TEST(VideoReaderTest, GrayIsTheGreyOfTheColourFrame) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  VideoReader video(testing::SmallSevenScenesVideo());
  const std::vector<Frame> frames = ReadAll(video);
  ASSERT_FALSE(frames.empty());
  for (const Frame& frame : {frames.front(), frames.back()}) {
    EXPECT_EQ(frame.colour.width, 64);
    EXPECT_EQ(frame.colour.height, 48);
    EXPECT_EQ(frame.colour.channels, 3);
    EXPECT_EQ(frame.gray.channels, 1);
    EXPECT_EQ(frame.gray.pixels, ToGray(frame.colour).pixels);
  }
  // Frames differ (the camera moves), so the frames are not one repeated.
  EXPECT_NE(frames.front().gray.pixels, frames.back().gray.pixels);
  EXPECT_THROW(video.Gray(), InternalError);
}

TEST(VideoReaderTest, ColourMatchesTheDecodedSourceFrame) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  // Full size, so that only MJPEG's loss separates video and source.
  const fs::path path = testing::MakeTempDir("video_full") / "full.avi";
  testing::MakeSevenScenesVideo(path, 0, 1, 2, kFps);
  VideoReader video(path);
  ASSERT_TRUE(video.Read());
  const ImageU8 colour = video.Colour();
  const ImageU8 source = ReadImage(testing::SharedPath(
      "data/sevenscenes_redkitchen/frame-000000.color.jpg"));
  ASSERT_EQ(colour.width, source.width);
  ASSERT_EQ(colour.height, source.height);
  ASSERT_EQ(colour.channels, source.channels);
  double sum_abs = 0.0;
  for (size_t i = 0; i < colour.pixels.size(); ++i) {
    sum_abs += std::abs(int{colour.pixels[i]} - int{source.pixels[i]});
  }
  // RGB order and no shift: a few grey levels of compression error.
  EXPECT_LT(sum_abs / colour.pixels.size(), 4.0);
}

// A copy cut at 60 % of its bytes: the frames before the cut come out
// exactly as from the whole file, the partly stored one does not, and the
// reader says the video ended early.
TEST(VideoReaderTest, TruncatedFileEndsEarlyWithExactFramesBeforeTheCut) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  VideoReader whole(testing::SmallSevenScenesVideo());
  const std::vector<Frame> reference = ReadAll(whole);
  const fs::path cut = testing::MakeTempDir("video_cut") / "cut.avi";
  testing::WriteTruncatedCopy(testing::SmallSevenScenesVideo(), cut, 0.6);
  VideoReader video(cut);
  EXPECT_EQ(video.announced_frames(), kFrames);
  const std::vector<Frame> frames = ReadAll(video);
  EXPECT_TRUE(video.ended_early());
  ASSERT_GE(frames.size(), 5u);
  ASSERT_LT(frames.size(), static_cast<size_t>(0.6 * kFrames));
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].gray.pixels, reference[i].gray.pixels) << i;
    EXPECT_EQ(frames[i].colour.pixels, reference[i].colour.pixels) << i;
  }
  // index() names the last good frame after the end.
  EXPECT_EQ(video.index(), static_cast<int>(frames.size()) - 1);
  EXPECT_NEAR(video.timestamp_s(), frames.back().timestamp_s, 1e-12);
}

// H.264 in mp4 with the index first (+faststart), so that a cut copy still
// opens: every frame with its time, and a cut copy ends early.
TEST(VideoReaderTest, H264Mp4IsReadAndACutCopyEndsEarly) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const fs::path dir = testing::MakeTempDir("video_mp4");
  const fs::path mp4 = dir / "small.mp4";
  const testing::CommandResult encoded = testing::RunCommand(
      "ffmpeg -nostdin -loglevel error -y -i '" +
      testing::SmallSevenScenesVideo().string() +
      "' -c:v libx264 -pix_fmt yuv420p -movflags +faststart '" + mp4.string() +
      "'");
  // Debian's ffmpeg (scripts/setup.sh) encodes H.264 with libx264.
  ASSERT_EQ(encoded.exit_code, 0) << encoded.err;
  VideoReader video(mp4);
  const std::vector<Frame> frames = ReadAll(video);
  ASSERT_EQ(static_cast<int>(frames.size()), kFrames);
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_NEAR(frames[i].timestamp_s, i / kFps, 1e-3) << i;
  }
  EXPECT_FALSE(video.ended_early());
  testing::WriteTruncatedCopy(mp4, dir / "cut.mp4", 0.6);
  VideoReader cut(dir / "cut.mp4");
  const std::vector<Frame> before_cut = ReadAll(cut);
  EXPECT_TRUE(cut.ended_early());
  EXPECT_GE(before_cut.size(), 1u);
  EXPECT_LT(before_cut.size(), static_cast<size_t>(kFrames));
}

TEST(VideoReaderTest, GarbageAndMissingFilesAreRefused) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const fs::path dir = testing::MakeTempDir("video_bad");
  std::ofstream(dir / "noise.mp4") << std::string(4096, 'x');
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { VideoReader video(dir / "noise.mp4"); }),
      (dir / "noise.mp4").string()));
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { VideoReader video(dir / "missing.mp4"); }),
      "is not a file"));
  // Only the container's header: nothing decodes.
  testing::WriteTruncatedCopy(
      testing::SmallSevenScenesVideo(), dir / "header.avi", 0.02);
  EXPECT_FALSE(testing::InputErrorOf([&] {
                 VideoReader video(dir / "header.avi");
               }).empty());
}

}  // namespace
}  // namespace vggt_slam
