#include "vggt_slam/sim/sequence.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

fs::path SevenScenes() {
  return testing::SharedPath("data/sevenscenes_redkitchen");
}

TEST(NetworkGridTest, FollowsVggtCropPreprocessing) {
  // 480 * 518 / 640 = 388.5 -> 27.75 patches -> 28 -> 392.
  const NetworkGrid vga = NetworkGrid::ForImage(640, 480);
  EXPECT_EQ(vga.width, 518);
  EXPECT_EQ(vga.height, 392);
  EXPECT_DOUBLE_EQ(vga.scale_x, 518.0 / 640.0);
  EXPECT_DOUBLE_EQ(vga.scale_y, 392.0 / 480.0);
  // 720 * 518 / 1280 = 291.375 -> 20.8 -> 21 patches -> 294.
  EXPECT_EQ(NetworkGrid::ForImage(1280, 720).height, 294);
  // 53 * 518 / 74 = 371 = 26.5 patches: Python rounds half to even -> 26.
  EXPECT_EQ(NetworkGrid::ForImage(74, 53).height, 364);
  // Portrait: 640 * 518 / 480 = 690.7 -> 49 patches = 686, cropped to 518;
  // the resize scale stays 686 / 640.
  const NetworkGrid portrait = NetworkGrid::ForImage(480, 640);
  EXPECT_EQ(portrait.height, 518);
  EXPECT_DOUBLE_EQ(portrait.scale_y, 686.0 / 640.0);
  EXPECT_THROW(NetworkGrid::ForImage(0, 480), InputError);
}

TEST(NetworkGridTest, GridIntrinsicsScaleFocalsAndCentreThePrincipalPoint) {
  Eigen::Matrix3d k;
  k << 585, 0, 320, 0, 585, 240, 0, 0, 1;
  const Eigen::Matrix3d grid_k =
      GridIntrinsics(k, NetworkGrid::ForImage(640, 480));
  EXPECT_DOUBLE_EQ(grid_k(0, 0), 585.0 * 518.0 / 640.0);
  EXPECT_DOUBLE_EQ(grid_k(1, 1), 585.0 * 392.0 / 480.0);
  EXPECT_DOUBLE_EQ(grid_k(0, 2), 259.0);
  EXPECT_DOUBLE_EQ(grid_k(1, 2), 196.0);
  EXPECT_EQ(grid_k(0, 1), 0.0);
}

TEST(SimSequenceTest, SevenScenesFramesPosesAndImages) {
  const SimSequence sequence =
      SimSequence::FromDataset(SevenScenes(), DatasetFormat::kSevenScenes);
  ASSERT_EQ(sequence.size(), 400u);
  EXPECT_TRUE(sequence.has_images());
  EXPECT_FALSE(sequence.is_synthetic());
  EXPECT_EQ(sequence.frame(0).name, "frame-000000.color.jpg");
  EXPECT_EQ(sequence.frame(399).timestamp_s, 399.0);
  // frame-000000.pose.txt, last column.
  EXPECT_NEAR(
      sequence.frame(0).world_from_cam.translation().x(), -0.34045634, 1e-8);
  EXPECT_NEAR(
      sequence.frame(0).world_from_cam.translation().z(), 0.29656917, 1e-8);
  EXPECT_EQ(sequence.grid().width, 518);
  EXPECT_EQ(sequence.grid().height, 392);
  EXPECT_DOUBLE_EQ(sequence.grid_intrinsics()(0, 0), 585.0 * 518.0 / 640.0);
}

TEST(SimSequenceTest, SevenScenesDepthIsResampledThroughTheGridCamera) {
  const SimSequence sequence =
      SimSequence::FromDataset(SevenScenes(), DatasetFormat::kSevenScenes);
  const ImageF depth = sequence.TrueDepth(0);
  const cv::Mat raw =
      cv::imread((SevenScenes() / "frame-000000.depth.png").string(),
                 cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  const auto raw_m = [&](int x, int y) {
    const int value = raw.at<uint16_t>(y, x);
    return (value == 0 || value == 65535) ? 0.0 : value / 1000.0;
  };
  int smooth = 0, invalid = 0;
  for (int v = 3; v < 388; v += 7) {
    for (int u = 3; u < 514; u += 7) {
      // Same ray in the 640x480 camera (fx = fy = 585, c = (320, 240)).
      const double x = (u - 259.0) * 585.0 / (585.0 * 518.0 / 640.0) + 320.0;
      const double y = (v - 196.0) * 585.0 / (585.0 * 392.0 / 480.0) + 240.0;
      const int x0 = static_cast<int>(std::floor(x));
      const int y0 = static_cast<int>(std::floor(y));
      const double d[4] = {raw_m(x0, y0),
                           raw_m(x0 + 1, y0),
                           raw_m(x0, y0 + 1),
                           raw_m(x0 + 1, y0 + 1)};
      const double lo = *std::min_element(d, d + 4);
      const double hi = *std::max_element(d, d + 4);
      if (lo > 0.0 && hi < 1.019 * lo) {
        const double ax = x - x0, ay = y - y0;
        const double bilinear = (1 - ay) * ((1 - ax) * d[0] + ax * d[1]) +
                                ay * ((1 - ax) * d[2] + ax * d[3]);
        EXPECT_NEAR(depth(v, u), bilinear, 1e-5 * bilinear) << u << "," << v;
        ++smooth;
      } else if (hi == 0.0) {
        EXPECT_EQ(depth(v, u), 0.0f) << u << "," << v;
        ++invalid;
      } else if (depth(v, u) > 0.0f && (lo == 0.0 || hi > 1.021 * lo)) {
        // At an edge: one of the neighbours' values, never a blend.
        EXPECT_TRUE(std::abs(depth(v, u) - d[0]) < 1e-6 ||
                    std::abs(depth(v, u) - d[1]) < 1e-6 ||
                    std::abs(depth(v, u) - d[2]) < 1e-6 ||
                    std::abs(depth(v, u) - d[3]) < 1e-6)
            << u << "," << v;
      }
    }
  }
  EXPECT_GT(smooth, 2000);
  EXPECT_GT(invalid, 0);
}

TEST(SimSequenceTest, GridRgbSamplesTheColourImage) {
  const SimSequence sequence =
      SimSequence::FromDataset(SevenScenes(), DatasetFormat::kSevenScenes);
  const std::vector<uint8_t> rgb = sequence.GridRgb(0);
  ASSERT_EQ(rgb.size(), 518u * 392u * 3u);
  const cv::Mat bgr = cv::imread(
      (SevenScenes() / "frame-000000.color.jpg").string(), cv::IMREAD_COLOR);
  // The grid centre (259, 196) is the ray through image pixel (320, 240).
  const size_t at = (196 * 518 + 259) * 3;
  const cv::Vec3b pixel = bgr.at<cv::Vec3b>(240, 320);
  EXPECT_EQ(rgb[at + 0], pixel[2]);
  EXPECT_EQ(rgb[at + 1], pixel[1]);
  EXPECT_EQ(rgb[at + 2], pixel[0]);
}

// A TUM-layout copy of 7-Scenes frames 0-9: depth in 1/5000 m, stamps
// 100 + i / 30 s, depth 5 ms later, ground truth 3 ms earlier, and one colour
// frame without depth.
fs::path MakeTumCopy() {
  const fs::path dir = testing::MakeTempDir("tum_layout");
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  fs::copy_file(SevenScenes() / "camera-intrinsics.txt",
                dir / "camera-intrinsics.txt");
  std::ofstream rgb(dir / "rgb.txt"), depth(dir / "depth.txt"),
      gt(dir / "groundtruth.txt");
  rgb << "# colour images\n";
  gt << "# timestamp tx ty tz qx qy qz qw\n";
  char line[256];
  for (int i = 0; i < 10; ++i) {
    char stem[32];
    std::snprintf(stem, sizeof(stem), "frame-%06d", i);
    const double t = 100.0 + i / 30.0;
    fs::copy_file(SevenScenes() / (std::string(stem) + ".color.jpg"),
                  dir / "rgb" / (std::string(stem) + ".jpg"));
    cv::Mat raw = cv::imread(
        (SevenScenes() / (std::string(stem) + ".depth.png")).string(),
        cv::IMREAD_UNCHANGED);
    cv::Mat tum(raw.size(), CV_16UC1);
    for (int y = 0; y < raw.rows; ++y) {
      for (int x = 0; x < raw.cols; ++x) {
        const int mm = raw.at<uint16_t>(y, x);
        tum.at<uint16_t>(y, x) =
            (mm == 65535 || mm * 5 > 65535) ? 0 : static_cast<uint16_t>(mm * 5);
      }
    }
    cv::imwrite((dir / "depth" / (std::string(stem) + ".png")).string(), tum);
    std::snprintf(line, sizeof(line), "%.6f rgb/%s.jpg\n", t, stem);
    rgb << line;
    std::snprintf(line, sizeof(line), "%.6f depth/%s.png\n", t + 0.005, stem);
    depth << line;
    std::ifstream pose_file(SevenScenes() / (std::string(stem) + ".pose.txt"));
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) pose_file >> m(r, c);
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
        m.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Quaterniond q(
        Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose()));
    std::snprintf(line,
                  sizeof(line),
                  "%.6f %.12f %.12f %.12f %.12f %.12f %.12f %.12f\n",
                  t - 0.003,
                  m(0, 3),
                  m(1, 3),
                  m(2, 3),
                  q.x(),
                  q.y(),
                  q.z(),
                  q.w());
    gt << line;
  }
  rgb << "200.000000 rgb/frame-000000.jpg\n";
  return dir;
}

TEST(SimSequenceTest, TumLayoutAssociatesColourDepthAndPose) {
  const fs::path dir = MakeTumCopy();
  const SimSequence tum = SimSequence::FromDataset(dir, DatasetFormat::kTum);
  const SimSequence seven =
      SimSequence::FromDataset(SevenScenes(), DatasetFormat::kSevenScenes);
  ASSERT_EQ(tum.size(), 10u);
  EXPECT_EQ(tum.num_skipped_frames(), 1);
  EXPECT_EQ(tum.frame(3).name, "rgb/frame-000003.jpg");
  EXPECT_NEAR(tum.frame(3).timestamp_s, 100.1, 1e-9);
  for (size_t i = 0; i < tum.size(); i += 3) {
    EXPECT_TRUE(tum.frame(i).world_from_cam.isApprox(
        seven.frame(i).world_from_cam, 1e-9));
  }
  const ImageF a = tum.TrueDepth(4);
  const ImageF b = seven.TrueDepth(4);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-5f);
  fs::remove_all(dir);
}

TEST(SimSequenceTest, TumLayoutReportsMalformedLists) {
  const fs::path dir = MakeTumCopy();
  std::ofstream(dir / "rgb.txt", std::ios::app) << "oops\n";
  try {
    SimSequence::FromDataset(dir, DatasetFormat::kTum);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("rgb.txt:13"), std::string::npos) << message;
  }
  fs::remove_all(dir);
}

TEST(SimSequenceTest, SevenScenesWithoutIntrinsicsIsAnError) {
  const fs::path dir = testing::MakeTempDir("seven_no_k");
  fs::copy_file(SevenScenes() / "frame-000000.pose.txt",
                dir / "frame-000000.pose.txt");
  try {
    SimSequence::FromDataset(dir, DatasetFormat::kSevenScenes);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("camera-intrinsics.txt"),
              std::string::npos)
        << error.what();
  }
  EXPECT_THROW(SimSequence::FromDataset(dir / "missing", DatasetFormat::kTum),
               InputError);
  fs::remove_all(dir);
}

TEST(SimSequenceTest, TrajectoryFramesAreRayCastFromTheScene) {
  Trajectory trajectory;
  for (int i = 0; i < 3; ++i) {
    Rigid3d pose = Rigid3d::Identity();
    pose.translation() = Eigen::Vector3d(0.1 * i, 0, 0);
    trajectory.timestamps_s.push_back(10.5 + i);
    trajectory.world_from_cam.push_back(pose);
  }
  SyntheticScene scene;
  scene.AddPlane(Eigen::Vector3d::UnitZ(), 2.0);
  const SimSequence sequence = SimSequence::FromTrajectory(
      trajectory, scene, TumDefaultIntrinsics(), 640, 480);
  ASSERT_EQ(sequence.size(), 3u);
  EXPECT_FALSE(sequence.has_images());
  EXPECT_TRUE(sequence.is_synthetic());
  EXPECT_EQ(sequence.frame(1).name, "11.500000.png");
  const ImageF depth = sequence.TrueDepth(2);
  EXPECT_EQ(depth.rows(), 392);
  EXPECT_EQ(depth.cols(), 518);
  EXPECT_NEAR(depth.minCoeff(), 2.0f, 1e-6);
  EXPECT_NEAR(depth.maxCoeff(), 2.0f, 1e-6);
  const std::vector<Eigen::Vector3d> points =
      sequence.TruePointsInCamera(0, 37);
  ASSERT_EQ(points.size(), 14u * 11u);
  for (const Eigen::Vector3d& p : points) EXPECT_NEAR(p.z(), 2.0, 1e-12);
  EXPECT_TRUE(sequence.GridRgb(0).empty());
}

}  // namespace
}  // namespace vggt_slam
