// The frame sources of reconstruct: an image folder and a video that ffmpeg
// makes from 7-Scenes frames at test time. The video tests are skipped when
// ffmpeg is missing.
#include "frame_source.h"

#include <gtest/gtest.h>

#include <fstream>

#include "vggt_slam/io/image.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

constexpr int kFrames = testing::kSmallVideoFrames;
constexpr double kFps = testing::kSmallVideoFps;

ReconstructOptions VideoOptions(const fs::path& video, int stride) {
  ReconstructOptions options;
  options.video_path = video;
  options.input.video_fps_stride = stride;
  options.output_path = testing::MakeTempDir("source_out");
  return options;
}

TEST(FrameSourceTest, VideoFramesAreNamedByIndexWithTheirTimes) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const ReconstructOptions options =
      VideoOptions(testing::SmallSevenScenesVideo(), 3);
  const std::unique_ptr<FrameSource> source = OpenFrameSource(options);
  EXPECT_EQ(source->num_expected(), 7);  // frames 0, 3, ..., 18
  source->Start(0);
  SourceFrame frame;
  int count = 0;
  while (source->Next(&frame)) {
    EXPECT_EQ(frame.input_index, count);
    EXPECT_EQ(frame.name, VideoFrameName(3 * count));
    EXPECT_NEAR(frame.timestamp_s, 3 * count / kFps, 1e-3);
    EXPECT_EQ(frame.gray.width, 64);
    EXPECT_TRUE(frame.error.empty());
    ++count;
  }
  EXPECT_EQ(count, 7);
  EXPECT_EQ(VideoFrameName(18), "frame_000018.png");
  ReconstructResult result;
  source->Summarize(&result);
  EXPECT_EQ(result.num_images, 7);
  EXPECT_EQ(result.num_listed, kFrames);
  EXPECT_EQ(result.video.frames_decoded, kFrames);
  EXPECT_FALSE(result.video.ended_early);
  EXPECT_TRUE(result.video.warning.empty());
}

TEST(FrameSourceTest, OnlyFramesAskedForAreWrittenOnceAsPng) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const ReconstructOptions options =
      VideoOptions(testing::SmallSevenScenesVideo(), 1);
  const std::unique_ptr<FrameSource> source = OpenFrameSource(options);
  source->Start(0);
  // A frame is written when asked for, from its own pixels, also after
  // later frames have been read (the keyframe decision comes after them).
  SourceFrame first;
  SourceFrame second;
  ASSERT_TRUE(source->Next(&first));
  ASSERT_TRUE(source->Next(&second));
  SourceFrame third;
  ASSERT_TRUE(source->Next(&third));
  const fs::path path = source->ImageFile(second);
  EXPECT_EQ(path, options.output_path / "frames" / "frame_000001.png");
  EXPECT_EQ(source->ImageFile(second), path);
  const ImageU8 written = ReadImage(path);
  EXPECT_EQ(written.pixels, source->Colour(second).pixels);
  EXPECT_EQ(ToGray(written).pixels, second.gray.pixels);
  EXPECT_NE(second.gray.pixels, third.gray.pixels);
  ASSERT_TRUE(source->Next(&third));
  int files = 0;
  for (const auto& entry :
       fs::directory_iterator(options.output_path / "frames")) {
    EXPECT_EQ(entry.path(), path);
    ++files;
  }
  EXPECT_EQ(files, 1);
}

// A resumed run starts at its last cached keyframe: the same frame, name
// and time as the first run saw there, and the cached keyframes' files.
TEST(FrameSourceTest, VideoResumesAtACachedFrame) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const ReconstructOptions options =
      VideoOptions(testing::SmallSevenScenesVideo(), 2);
  SourceFrame first_run;
  fs::path cached_file;
  {
    const std::unique_ptr<FrameSource> source = OpenFrameSource(options);
    source->Start(0);
    for (int i = 0; i <= 4; ++i) ASSERT_TRUE(source->Next(&first_run));
    cached_file = source->ImageFile(first_run);
  }
  const std::unique_ptr<FrameSource> source = OpenFrameSource(options);
  FramePrediction cached;
  cached.image_name = first_run.name;
  cached.timestamp_s = first_run.timestamp_s;
  const std::optional<InputImage> image = source->CachedFrame(4, cached);
  ASSERT_TRUE(image.has_value());
  EXPECT_EQ(image->path, cached_file);
  EXPECT_EQ(image->timestamp_s, first_run.timestamp_s);
  EXPECT_FALSE(source->CachedFrame(3, cached).has_value());
  source->Start(4);
  SourceFrame resumed;
  ASSERT_TRUE(source->Next(&resumed));
  EXPECT_EQ(resumed.input_index, 4);
  EXPECT_EQ(resumed.name, "frame_000008.png");
  EXPECT_EQ(resumed.timestamp_s, first_run.timestamp_s);
  EXPECT_EQ(resumed.gray.pixels, first_run.gray.pixels);
  fs::remove(cached_file);
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { source->CachedFrame(4, cached); }),
      "cannot resume"));
}

TEST(FrameSourceTest, TruncatedVideoEndsWithOneLineNamingTheLastGoodFrame) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const fs::path cut = testing::MakeTempDir("source_cut") / "cut.avi";
  testing::WriteTruncatedCopy(testing::SmallSevenScenesVideo(), cut, 0.6);
  const std::unique_ptr<FrameSource> source =
      OpenFrameSource(VideoOptions(cut, 1));
  source->Start(0);
  SourceFrame frame;
  int count = 0;
  while (source->Next(&frame)) ++count;
  ASSERT_GT(count, 2);
  ASSERT_LT(count, kFrames);
  ReconstructResult result;
  source->Summarize(&result);
  const VideoSummary& video = result.video;
  EXPECT_TRUE(video.ended_early);
  EXPECT_EQ(video.last_good_frame, count - 1);
  EXPECT_EQ(video.announced_frames, kFrames);
  EXPECT_EQ(result.num_images, count);
  EXPECT_EQ(video.warning.find('\n'), std::string::npos);
  for (const std::string& part :
       {cut.string() + " ends early: frame " + std::to_string(count),
        "used frames 0-" + std::to_string(count - 1)}) {
    EXPECT_TRUE(testing::Contains(video.warning, part)) << video.warning;
  }
}

TEST(FrameSourceTest, VideoFingerprintFollowsTheContent) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const fs::path dir = testing::MakeTempDir("source_fingerprint");
  fs::copy_file(testing::SmallSevenScenesVideo(), dir / "a.avi");
  testing::WriteTruncatedCopy(
      testing::SmallSevenScenesVideo(), dir / "b.avi", 0.9);
  const auto names = [&](const fs::path& video) {
    return OpenFrameSource(VideoOptions(video, 1))->FingerprintNames();
  };
  EXPECT_EQ(names(dir / "a.avi"), names(testing::SmallSevenScenesVideo()));
  EXPECT_NE(names(dir / "b.avi"), names(testing::SmallSevenScenesVideo()));
}

TEST(FrameSourceTest, ImageFolderGivesItsFilesAndSkipsUndecodableOnes) {
  const fs::path folder = testing::MakeTempDir("source_images");
  const fs::path kitchen = testing::SharedPath("data/sevenscenes_redkitchen");
  fs::create_symlink(kitchen / "frame-000000.color.jpg",
                     folder / "frame-000000.color.jpg");
  std::ofstream(folder / "frame-000001.color.jpg") << "not a jpeg";
  ReconstructOptions options;
  options.image_path = folder;
  const std::unique_ptr<FrameSource> source = OpenFrameSource(options);
  EXPECT_EQ(source->num_expected(), 2);
  EXPECT_EQ(source->FingerprintNames(),
            (std::vector<std::string>{"frame-000000.color.jpg",
                                      "frame-000001.color.jpg"}));
  source->Start(0);
  SourceFrame frame;
  ASSERT_TRUE(source->Next(&frame));
  // Image files are decoded by Decode (on the reading threads), once.
  EXPECT_FALSE(frame.decoded);
  EXPECT_TRUE(frame.gray.empty());
  source->Decode(&frame);
  EXPECT_TRUE(frame.decoded);
  EXPECT_TRUE(frame.error.empty());
  EXPECT_EQ(source->ImageFile(frame), folder / "frame-000000.color.jpg");
  EXPECT_EQ(ToGray(source->Colour(frame)).width, frame.gray.width);
  ASSERT_TRUE(source->Next(&frame));
  EXPECT_TRUE(frame.error.empty());
  source->Decode(&frame);
  EXPECT_FALSE(frame.error.empty());
  EXPECT_TRUE(frame.gray.empty());
  EXPECT_FALSE(source->Next(&frame));
  FramePrediction cached;
  cached.image_name = "frame-000001.color.jpg";
  EXPECT_TRUE(source->CachedFrame(1, cached).has_value());
  EXPECT_FALSE(source->CachedFrame(0, cached).has_value());
  EXPECT_FALSE(source->CachedFrame(2, cached).has_value());
}

}  // namespace
}  // namespace vggt_slam
