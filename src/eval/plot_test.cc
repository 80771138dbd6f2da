#include "vggt_slam/eval/plot.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/imgcodecs.hpp>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

// Pixels whose channels differ clearly: the colour-coded estimate (the grid,
// text and ground truth are grey).
int ColouredPixels(const cv::Mat& image) {
  int count = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      const int spread =
          std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]});
      if (spread > 60) ++count;
    }
  }
  return count;
}

TEST(WriteTrajectoryPlot, WritesADecodablePngWithTheEstimateDrawn) {
  EvaluationOptions options;
  options.alignment = TrajectoryAlignment::kSe3;
  const EvaluationResult result = EvaluateTrajectoryFiles(
      options,
      testing::SharedPath("data/evo_test_data/fr2_desk_groundtruth.txt"),
      testing::SharedPath("data/evo_test_data/fr2_desk_ORB.txt"));
  const fs::path path = testing::MakeTempDir("plot") / "trajectory.png";
  WriteTrajectoryPlot(path, result, options);
  ASSERT_TRUE(fs::exists(path));
  EXPECT_GT(fs::file_size(path), 10000u);
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 1280);
  EXPECT_EQ(image.rows, 960);
  // The colour bar alone is 26 x 840 coloured pixels; the trajectory adds more.
  EXPECT_GT(ColouredPixels(image), 26 * 800 + 5000);
  // A white background with dark text and lines on it.
  EXPECT_EQ(image.at<cv::Vec3b>(5, 5), cv::Vec3b(255, 255, 255));
}

TEST(WriteTrajectoryPlot, ReportsAnUnwritableFolder) {
  const Trajectory line = [] {
    Trajectory t;
    for (int i = 0; i < 5; ++i) {
      t.timestamps_s.push_back(i);
      Rigid3d pose = Rigid3d::Identity();
      pose.translation() = Eigen::Vector3d(i, i * i, 0);
      t.world_from_cam.push_back(pose);
    }
    return t;
  }();
  EvaluationOptions options;
  const EvaluationResult result = EvaluateTrajectories(options, line, line);
  EXPECT_THROW(
      WriteTrajectoryPlot("/nonexistent-folder/plot.png", result, options),
      InputError);
}

}  // namespace
}  // namespace vggt_slam
