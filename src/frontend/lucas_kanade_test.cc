#include "lucas_kanade.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <string>
#include <vector>

#include "vggt_slam/io/image.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

cv::Mat SevenScenesFrame(int index) {
  char name[64];
  std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", index);
  const ImageU8 gray = ReadGrayImage(
      testing::SharedPath(std::string("data/sevenscenes_redkitchen/") + name));
  return cv::Mat(gray.height,
                 gray.width,
                 CV_8UC1,
                 const_cast<uint8_t*>(gray.pixels.data()))
      .clone();
}

// METHOD.md §2's corners.
std::vector<cv::Point2f> Corners(const cv::Mat& gray) {
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray, corners, 1000, 0.01, 8, cv::noArray(), 7);
  return corners;
}

struct Tracks {
  std::vector<cv::Point2f> points;
  std::vector<uint8_t> status;
};

// OpenCV's tracker with the options LucasKanadeOptions defaults to.
Tracks OpenCvTracks(const cv::Mat& keyframe,
                    const cv::Mat& frame,
                    const std::vector<cv::Point2f>& corners,
                    const LucasKanadeOptions& options = LucasKanadeOptions()) {
  Tracks tracks;
  cv::calcOpticalFlowPyrLK(
      keyframe,
      frame,
      corners,
      tracks.points,
      tracks.status,
      cv::noArray(),
      cv::Size(options.window_px, options.window_px),
      options.max_level,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                       options.max_iterations,
                       options.epsilon));
  return tracks;
}

Tracks OurTracks(const LucasKanadeTemplate& tracker,
                 const cv::Mat& frame,
                 LucasKanadeKernel kernel = LucasKanadeKernel::kFastest) {
  Tracks tracks;
  tracker.Track(frame, &tracks.points, &tracks.status, kernel);
  return tracks;
}

// How far our tracks are from OpenCV's.
struct Agreement {
  int num_status_differ = 0;
  int num_tracked = 0;        // tracked by both
  int num_within = 0;         // of those, within `tolerance` px
  int num_within_coarse = 0;  // of those, within 0.05 px
  double mean_disparity_difference = 0.0;
};

Agreement Compare(const Tracks& ours,
                  const Tracks& reference,
                  const std::vector<cv::Point2f>& corners,
                  double tolerance) {
  Agreement agreement;
  double ours_sum = 0.0, reference_sum = 0.0;
  int ours_count = 0, reference_count = 0;
  for (size_t i = 0; i < corners.size(); ++i) {
    if (ours.status[i] != reference.status[i]) ++agreement.num_status_differ;
    if (ours.status[i] != 0) {
      ours_sum += cv::norm(ours.points[i] - corners[i]);
      ++ours_count;
    }
    if (reference.status[i] != 0) {
      reference_sum += cv::norm(reference.points[i] - corners[i]);
      ++reference_count;
    }
    if (ours.status[i] == 0 || reference.status[i] == 0) continue;
    ++agreement.num_tracked;
    const double difference = cv::norm(ours.points[i] - reference.points[i]);
    if (difference <= tolerance) ++agreement.num_within;
    if (difference <= 0.05) ++agreement.num_within_coarse;
  }
  agreement.mean_disparity_difference =
      std::abs(ours_sum / std::max(ours_count, 1) -
               reference_sum / std::max(reference_count, 1));
  return agreement;
}

TEST(LucasKanadeTest, TracksAsOpenCvDoesOnRealFrames) {
  // 7-Scenes kitchen: the keyframe against frames from 1 to 12 frames later
  // (0.5 to ~60 px of motion). OpenCV sums in float, we in exact integers:
  // the tracks may differ by rounding, which can move where an iteration
  // stops (OpenCV's own stopping step is 0.01 px), or a corner's status
  // where its tensor or window sits on OpenCV's threshold. With Debian's
  // OpenCV 4.6 no status differs and all tracks agree to 0.01 px.
  const cv::Mat keyframe = SevenScenesFrame(0);
  const std::vector<cv::Point2f> corners = Corners(keyframe);
  ASSERT_GT(corners.size(), 500u);
  const LucasKanadeTemplate tracker(keyframe, corners, LucasKanadeOptions());
  EXPECT_EQ(tracker.max_level(), 3);
  for (int later : {1, 4, 8, 12}) {
    const cv::Mat frame = SevenScenesFrame(later);
    const Tracks reference = OpenCvTracks(keyframe, frame, corners);
    const Agreement agreement =
        Compare(OurTracks(tracker, frame), reference, corners, 1e-3);
    SCOPED_TRACE("frame " + std::to_string(later));
    EXPECT_LE(agreement.num_status_differ, 2);
    EXPECT_GT(agreement.num_tracked, 500);
    EXPECT_GE(agreement.num_within, agreement.num_tracked * 99 / 100);
    EXPECT_GE(agreement.num_within_coarse, agreement.num_tracked * 995 / 1000);
    EXPECT_LT(agreement.mean_disparity_difference, 1e-3);
  }
}

// Stripes of period 4 px, strong across x and weak across y (a usable
// tensor with gradients near Scharr's maximum), and a frame that is white
// where the stripes' x gradient is positive and black where it is not: the
// first iteration's window sums are then as large as the kernels' int32
// lanes must hold.
cv::Mat Stripes() {
  cv::Mat stripes(240, 320, CV_8UC1);
  for (int y = 0; y < stripes.rows; ++y) {
    for (int x = 0; x < stripes.cols; ++x) {
      stripes.at<uint8_t>(y, x) =
          static_cast<uint8_t>(200 * ((x / 2) % 2) + 55 * ((y / 2) % 2));
    }
  }
  return stripes;
}

cv::Mat AgainstTheGradient(const cv::Mat& image) {
  cv::Mat dx;
  cv::Scharr(image, dx, CV_32F, 1, 0);
  cv::Mat frame(image.size(), CV_8UC1);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      frame.at<uint8_t>(y, x) = dx.at<float>(y, x) > 0 ? 255 : 0;
    }
  }
  return frame;
}

void ExpectIdentical(const Tracks& fast, const Tracks& portable) {
  ASSERT_EQ(fast.points.size(), portable.points.size());
  for (size_t i = 0; i < fast.points.size(); ++i) {
    ASSERT_EQ(fast.status[i], portable.status[i]) << i;
    ASSERT_EQ(fast.points[i].x, portable.points[i].x) << i;
    ASSERT_EQ(fast.points[i].y, portable.points[i].y) << i;
  }
}

TEST(LucasKanadeTest, TheKernelsGiveIdenticalTracks) {
  // The sums are exact integers, so the AVX2 and portable kernels (the
  // keyframe's windows and the per-iteration sums) must agree to the bit,
  // for every chunk layout: 1 to 4 chunks (templated), 5 to 16 (the
  // general kernel), and over 128 px (portable in both).
#if defined(__x86_64__)
  // On x86-64 the fast kernels are built in and used wherever the CPU has
  // AVX2, so that this test compares two different implementations there.
  EXPECT_EQ(LucasKanadeTemplate::HasFastKernels(),
            __builtin_cpu_supports("avx2") != 0);
#endif
  const cv::Mat keyframe = SevenScenesFrame(100);
  const cv::Mat frame = SevenScenesFrame(106);
  std::vector<cv::Point2f> corners = Corners(keyframe);
  corners.resize(std::min<size_t>(corners.size(), 150));
  const cv::Mat stripes = Stripes();
  const cv::Mat moved = AgainstTheGradient(stripes);
  std::vector<cv::Point2f> stripe_corners;
  for (int y = 40; y < 200; y += 22) {
    for (int x = 40; x < 280; x += 26) stripe_corners.emplace_back(x + 0.5f, y);
  }
  for (int window : {8, 15, 16, 21, 32, 33, 40, 80, 128, 136}) {
    SCOPED_TRACE("window " + std::to_string(window));
    LucasKanadeOptions options;
    options.window_px = window;
    const LucasKanadeTemplate fast(keyframe, corners, options);
    const LucasKanadeTemplate portable(
        keyframe, corners, options, LucasKanadeKernel::kPortable);
    ExpectIdentical(OurTracks(fast, frame),
                    OurTracks(portable, frame, LucasKanadeKernel::kPortable));
    const LucasKanadeTemplate fast_stripes(stripes, stripe_corners, options);
    const LucasKanadeTemplate portable_stripes(
        stripes, stripe_corners, options, LucasKanadeKernel::kPortable);
    ExpectIdentical(
        OurTracks(fast_stripes, moved),
        OurTracks(portable_stripes, moved, LucasKanadeKernel::kPortable));
  }
}

TEST(LucasKanadeTest, RejectsAKeyframeThatIsNotGrey) {
  EXPECT_THROW(
      LucasKanadeTemplate(cv::Mat(240, 320, CV_8UC3), {}, LucasKanadeOptions()),
      InputError);
}

TEST(LucasKanadeTest, RecoversAKnownShift) {
  // A smooth random texture moved by (+6.25, -3.5) px: every well-textured
  // corner away from the edges moves by that much.
  cv::Mat noise(60, 80, CV_32FC1);
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::Mat texture;
  cv::resize(noise, texture, cv::Size(640, 480), 0, 0, cv::INTER_CUBIC);
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 6.25, 0, 1, -3.5);
  cv::Mat moved;
  cv::warpAffine(texture,
                 moved,
                 shift,
                 texture.size(),
                 cv::INTER_CUBIC,
                 cv::BORDER_REFLECT_101);
  cv::Mat keyframe, frame;
  texture.convertTo(keyframe, CV_8UC1);
  moved.convertTo(frame, CV_8UC1);
  const std::vector<cv::Point2f> corners = Corners(keyframe);
  const LucasKanadeTemplate tracker(keyframe, corners, LucasKanadeOptions());
  const Tracks tracks = OurTracks(tracker, frame);
  int num_inside = 0, num_right = 0;
  for (size_t i = 0; i < corners.size(); ++i) {
    const cv::Point2f c = corners[i];
    if (c.x < 30 || c.y < 30 || c.x > 610 || c.y > 450) continue;
    ++num_inside;
    const cv::Point2f motion = tracks.points[i] - c;
    if (tracks.status[i] != 0 && std::abs(motion.x - 6.25f) < 0.1f &&
        std::abs(motion.y + 3.5f) < 0.1f) {
      ++num_right;
    }
  }
  ASSERT_GT(num_inside, 200);
  EXPECT_GE(num_right, num_inside * 95 / 100);
}

TEST(LucasKanadeTest, MatchesOpenCvAtTheEdgesAndOnSmallPyramids) {
  // A 90x70 crop and a 15 px window: the pyramid stops at level 2 (23x18;
  // 12x9 would be no larger than the window), windows hang over every
  // edge, and a 40 px shift carries corners off the image (lost: status 0).
  const cv::Mat full = SevenScenesFrame(0);
  const cv::Mat keyframe = full(cv::Rect(300, 200, 90, 70)).clone();
  const cv::Mat frame = full(cv::Rect(340, 205, 90, 70)).clone();
  const std::vector<cv::Point2f> corners = Corners(keyframe);
  ASSERT_GT(corners.size(), 20u);
  LucasKanadeOptions options;
  options.window_px = 15;  // two chunks overlapping by one column
  const LucasKanadeTemplate tracker(keyframe, corners, options);
  EXPECT_EQ(tracker.max_level(), 2);
  const Tracks ours = OurTracks(tracker, frame);
  const Tracks reference = OpenCvTracks(keyframe, frame, corners, options);
  int num_lost = 0;
  for (uint8_t s : reference.status) num_lost += s == 0 ? 1 : 0;
  EXPECT_GT(num_lost, 0);
  const Agreement agreement = Compare(ours, reference, corners, 1e-3);
  EXPECT_LE(agreement.num_status_differ, 1);
  EXPECT_GT(agreement.num_tracked, 10);
  EXPECT_GE(agreement.num_within_coarse, agreement.num_tracked - 1);
}

TEST(LucasKanadeTest, RejectsWindowsNarrowerThanAChunk) {
  LucasKanadeOptions options;
  options.window_px = 7;
  const cv::Mat image(64, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(LucasKanadeTemplate(image, {}, options), InputError);
}

}  // namespace
}  // namespace vggt_slam
