#include "vggt_slam/frontend/keyframes.h"

#include <gtest/gtest.h>

#include <deque>
#include <fstream>
#include <future>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "vggt_slam/io/image.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// A textured image with structure at several scales (like a real scene, so
// that every pyramid level has something to track), large enough that the
// shifted windows stay inside it.
cv::Mat TexturedCanvas(int width, int height) {
  cv::RNG rng(7);
  cv::Mat sum(height, width, CV_32FC1, cv::Scalar(0));
  for (int cell : {64, 24, 8}) {
    cv::Mat noise(height / cell + 2, width / cell + 2, CV_32FC1);
    rng.fill(noise, cv::RNG::UNIFORM, 0.0, 1.0);
    cv::Mat layer;
    cv::resize(noise, layer, cv::Size(), cell, cell, cv::INTER_CUBIC);
    sum += layer(cv::Rect(0, 0, width, height));
  }
  cv::Mat canvas;
  sum.convertTo(canvas, CV_8UC1, 255.0 / 3.0);
  return canvas;
}

// The 320x240 window of `canvas` whose left edge is at `x`.
cv::Mat Window(const cv::Mat& canvas, int x) {
  return canvas(cv::Rect(x, 40, 320, 240)).clone();
}

TEST(KeyframeSelectorTest, PureTranslationTriggersAtTheDisparityThreshold) {
  const cv::Mat canvas = TexturedCanvas(800, 320);
  KeyframeSelector selector;
  // 7 px per frame: the keyframe at x = 0 is followed by 7 frames below
  // 50 px (7 ... 49) and the 8th frame at 56 px becomes the next keyframe.
  std::vector<int> keyframes;
  for (int frame = 0; frame <= 20; ++frame) {
    const KeyframeDecision decision =
        selector.Process(Window(canvas, 7 * frame));
    if (decision.is_keyframe) keyframes.push_back(frame);
    if (frame > 0 && !decision.is_keyframe) {
      EXPECT_GT(decision.num_tracked, 100) << frame;
    }
    if (frame == 7) {
      EXPECT_NEAR(decision.mean_disparity_px, 49.0, 0.5);
    }
  }
  EXPECT_EQ(keyframes, (std::vector<int>{0, 8, 16}));
  EXPECT_EQ(selector.num_keyframes(), 3);
  EXPECT_EQ(selector.num_frames(), 21);
}

TEST(KeyframeSelectorTest, FirstFrameIsAKeyframe) {
  KeyframeSelector selector;
  const KeyframeDecision decision =
      selector.Process(Window(TexturedCanvas(800, 320), 0));
  EXPECT_TRUE(decision.is_keyframe);
  EXPECT_EQ(decision.reason, "first frame");
}

TEST(KeyframeSelectorTest, TexturelessFramesLoseTrackAndBecomeKeyframes) {
  KeyframeSelector selector;
  const cv::Mat blank(240, 320, CV_8UC1, cv::Scalar(128));
  EXPECT_TRUE(selector.Process(blank).is_keyframe);
  const KeyframeDecision second = selector.Process(blank);
  EXPECT_TRUE(second.is_keyframe);
  EXPECT_EQ(second.reason, "lost track");
  EXPECT_EQ(second.num_tracked, 0);
}

TEST(KeyframeSelectorTest, IdenticalFramesAreNotKeyframes) {
  KeyframeSelector selector;
  const cv::Mat image = Window(TexturedCanvas(800, 320), 0);
  selector.Process(image);
  const KeyframeDecision decision = selector.Process(image);
  EXPECT_FALSE(decision.is_keyframe);
  EXPECT_LT(decision.mean_disparity_px, 0.05);
}

TEST(KeyframeSelectorTest, RejectsBadImages) {
  KeyframeSelector selector;
  EXPECT_THROW(selector.Process(cv::Mat()), InputError);
  EXPECT_THROW(selector.Process(cv::Mat(10, 10, CV_8UC3)), InputError);
  selector.Process(cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)));
  try {
    selector.Process(cv::Mat(100, 320, CV_8UC1, cv::Scalar(0)));
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("320x100"), std::string::npos)
        << error.what();
  }
}

TEST(KeyframeSelectorTest, RejectsBadOptions) {
  KeyframeSelectorOptions options;
  options.min_disparity_px = 0.0;
  std::string why;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("min_disparity_px"), std::string::npos);
  EXPECT_THROW(KeyframeSelector{options}, InputError);
}

// One recorded frame of testdata/keyframe_decisions.txt.
struct RecordedDecision {
  std::string sequence;
  std::string image;
  bool is_keyframe = false;
  std::string reason;
};

std::vector<RecordedDecision> ReadRecordedDecisions() {
  std::ifstream file(testing::SourceDir() /
                     "src/frontend/testdata/keyframe_decisions.txt");
  std::vector<RecordedDecision> decisions;
  std::string line;
  while (std::getline(file, line)) {
    if (line.empty() || line.front() == '#') continue;
    std::istringstream fields(line);
    RecordedDecision decision;
    int is_keyframe = 0;
    fields >> decision.sequence >> decision.image >> is_keyframe >> std::ws;
    std::getline(fields, decision.reason);
    decision.is_keyframe = is_keyframe == 1;
    if (decision.reason == "-") decision.reason.clear();
    decisions.push_back(decision);
  }
  return decisions;
}

TEST(KeyframeSelectorTest, RealSequencesKeepTheRecordedDecisions) {
  // 150 frames of 7-Scenes (JPEG: decoded as luma) and 17 of TUM fr3 (PNG:
  // RGB to grey), through the reader that reconstruct uses for tracking.
  // The reference was recorded before issue 16 made decoding and tracking
  // faster; the decisions must not move.
  const std::vector<RecordedDecision> recorded = ReadRecordedDecisions();
  ASSERT_EQ(recorded.size(), 167u);
  std::string sequence;
  std::unique_ptr<KeyframeSelector> selector;
  int num_keyframes = 0;
  for (const RecordedDecision& expected : recorded) {
    if (expected.sequence != sequence) {
      sequence = expected.sequence;
      selector = std::make_unique<KeyframeSelector>();
    }
    const ImageU8 gray = ReadGrayImage(
        testing::SharedPath("data/" + sequence + "/" + expected.image));
    ASSERT_EQ(gray.channels, 1);
    const cv::Mat view(gray.height,
                       gray.width,
                       CV_8UC1,
                       const_cast<uint8_t*>(gray.pixels.data()));
    const KeyframeDecision decision = selector->Process(view);
    EXPECT_EQ(decision.is_keyframe, expected.is_keyframe) << expected.image;
    EXPECT_EQ(decision.reason, expected.reason) << expected.image;
    // The rule itself (METHOD.md §2).
    if (decision.reason == "disparity") {
      EXPECT_GT(decision.mean_disparity_px, 50.0) << expected.image;
    } else if (!decision.is_keyframe) {
      EXPECT_LE(decision.mean_disparity_px, 50.0) << expected.image;
      EXPECT_GE(decision.num_tracked, 10) << expected.image;
    }
    num_keyframes += decision.is_keyframe ? 1 : 0;
  }
  EXPECT_EQ(num_keyframes, 18);
}

TEST(KeyframeSelectorTest, FramesEvaluatedAheadGetTheSequentialDecisions) {
  // What reconstruct's reading side does: up to four frames are tracked at
  // once, on other threads, against the keyframe that is the last one when
  // they start; a frame whose keyframe has been superseded by the time its
  // turn comes is evaluated again. The decisions must be Process's, to the
  // last bit of the disparity.
  std::vector<ImageU8> frames;
  for (const RecordedDecision& recorded : ReadRecordedDecisions()) {
    if (recorded.sequence != "sevenscenes_redkitchen") continue;
    frames.push_back(ReadGrayImage(testing::SharedPath(
        "data/" + recorded.sequence + "/" + recorded.image)));
  }
  ASSERT_EQ(frames.size(), 150u);
  const auto view = [&](size_t i) {
    return cv::Mat(frames[i].height,
                   frames[i].width,
                   CV_8UC1,
                   const_cast<uint8_t*>(frames[i].pixels.data()));
  };
  KeyframeSelector sequential;
  KeyframeSelector ahead;
  struct Pending {
    size_t frame;
    std::shared_ptr<const KeyframeReference> reference;
    std::future<KeyframeDecision> decision;
  };
  std::deque<Pending> window;
  size_t next = 0;
  int num_evaluated_again = 0;
  const auto launch = [&](size_t frame) {
    std::shared_ptr<const KeyframeReference> reference = ahead.reference();
    std::future<KeyframeDecision> decision =
        std::async(std::launch::async, [&ahead, &view, frame, reference] {
          return ahead.Evaluate(reference.get(), view(frame));
        });
    return Pending{frame, std::move(reference), std::move(decision)};
  };
  for (size_t i = 0; i < frames.size(); ++i) {
    while (next < frames.size() && window.size() < 4) {
      window.push_back(launch(next++));
    }
    Pending pending = std::move(window.front());
    window.pop_front();
    ASSERT_EQ(pending.frame, i);
    KeyframeDecision decision = pending.decision.get();
    if (pending.reference != ahead.reference()) {
      decision = ahead.Evaluate(ahead.reference().get(), view(i));
      ++num_evaluated_again;
    }
    ahead.Commit(view(i), decision);
    const KeyframeDecision expected = sequential.Process(view(i));
    EXPECT_EQ(decision.is_keyframe, expected.is_keyframe) << i;
    EXPECT_EQ(decision.reason, expected.reason) << i;
    EXPECT_EQ(decision.num_tracked, expected.num_tracked) << i;
    EXPECT_EQ(decision.mean_disparity_px, expected.mean_disparity_px) << i;
  }
  EXPECT_EQ(ahead.num_frames(), 150);
  EXPECT_EQ(ahead.num_keyframes(), sequential.num_keyframes());
  // Each keyframe supersedes the frames already launched behind it.
  EXPECT_GT(num_evaluated_again, 0);
}

TEST(KeyframeSelectorTest, EvaluateLeavesTheSelectorAsItWas) {
  const cv::Mat canvas = TexturedCanvas(800, 320);
  KeyframeSelector selector;
  selector.Process(Window(canvas, 0));
  const std::shared_ptr<const KeyframeReference> reference =
      selector.reference();
  const KeyframeDecision far =
      selector.Evaluate(reference.get(), Window(canvas, 200));
  EXPECT_TRUE(far.is_keyframe);
  EXPECT_EQ(far.reason, "disparity");
  EXPECT_EQ(selector.reference(), reference);
  EXPECT_EQ(selector.num_frames(), 1);
  EXPECT_EQ(selector.num_keyframes(), 1);
  // Committing the decision makes the frame the reference.
  selector.Commit(Window(canvas, 200), far);
  EXPECT_NE(selector.reference(), reference);
  EXPECT_EQ(selector.num_keyframes(), 2);
  EXPECT_THROW(selector.Evaluate(reference.get(), cv::Mat(10, 10, CV_8UC1)),
               InputError);
}

}  // namespace
}  // namespace vggt_slam
