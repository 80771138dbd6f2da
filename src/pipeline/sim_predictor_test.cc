#include "vggt_slam/pipeline/sim_predictor.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

// The reference is read here straight from the 7-Scenes files (not through
// SimSequence): 4x4 camera-to-world poses, 16-bit depth in millimetres (0
// and 65535 invalid), f = 585 px, principal point (320, 240), 640x480.
constexpr double kFocalPx = 585.0;
constexpr int kImageWidth = 640;
constexpr int kImageHeight = 480;
// VGGT's crop grid for 640x480 (METHOD.md §3): 518 wide, 480 * 518 / 640 =
// 388.5 rounded to a multiple of 14 = 392.
constexpr int kGridWidth = 518;
constexpr int kGridHeight = 392;

fs::path Dataset() {
  return testing::SharedPath("data/sevenscenes_redkitchen");
}

std::string FrameStem(int frame) {
  char name[32];
  std::snprintf(name, sizeof(name), "frame-%06d", frame);
  return name;
}

Rigid3d WorldFromCam(int frame) {
  std::ifstream in(Dataset() / (FrameStem(frame) + ".pose.txt"));
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) in >> m(r, c);
  }
  EXPECT_TRUE(in) << "pose of frame " << frame;
  // The files' rotations are orthonormal only to ~1e-4: use the nearest
  // rotation (polar decomposition), as any rigid-motion reference must.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      m.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Rigid3d pose = Rigid3d::Identity();
  pose.linear() = svd.matrixU() * svd.matrixV().transpose();
  EXPECT_NEAR(pose.linear().determinant(), 1.0, 1e-12);
  pose.translation() = m.topRightCorner<3, 1>();
  return pose;
}

cv::Mat DepthMm(int frame) {
  const cv::Mat depth =
      cv::imread((Dataset() / (FrameStem(frame) + ".depth.png")).string(),
                 cv::IMREAD_ANYDEPTH);
  EXPECT_EQ(depth.type(), CV_16U);
  return depth;
}

bool ValidMm(uint16_t mm) { return mm != 0 && mm != 65535; }

double MedianDepthM(const cv::Mat& depth_mm) {
  std::vector<double> values;
  for (int y = 0; y < depth_mm.rows; ++y) {
    for (int x = 0; x < depth_mm.cols; ++x) {
      const uint16_t mm = depth_mm.at<uint16_t>(y, x);
      if (ValidMm(mm)) values.push_back(mm / 1000.0);
    }
  }
  std::nth_element(
      values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

KeyframeImage Keyframe(int frame, int keyframe_index) {
  KeyframeImage keyframe;
  keyframe.keyframe_index = keyframe_index;
  keyframe.input_index = frame;
  keyframe.image_name = FrameStem(frame) + ".color.jpg";
  keyframe.path = Dataset() / keyframe.image_name;
  keyframe.timestamp_s = 1000.0 + frame;
  return keyframe;
}

SimPredictorOptions NoiseFree() {
  SimPredictorOptions options;
  options.dataset_path = Dataset();
  options.noise = SimNoiseOptions::None();
  return options;
}

TEST(SimPredictor, NoiseFreeSubmapIsTheGroundTruthUpToItsScale) {
  SimSubmapPredictor predictor(NoiseFree());
  const std::vector<int> frames = {0, 20, 40, 60};
  std::vector<KeyframeImage> keyframes;
  for (size_t f = 0; f < frames.size(); ++f) {
    keyframes.push_back(Keyframe(frames[f], 10 + static_cast<int>(f)));
  }
  std::vector<const KeyframeImage*> inputs;
  for (const KeyframeImage& keyframe : keyframes) inputs.push_back(&keyframe);
  PredictorTiming timing;
  const SubmapPrediction prediction =
      predictor.PredictSubmap(inputs, 5, true, &timing);
  EXPECT_EQ(prediction.submap_index, 5);
  EXPECT_TRUE(prediction.is_loop_closure);
  ASSERT_EQ(prediction.frames.size(), frames.size());
  EXPECT_GT(timing.network_s, 0.0);

  // The declared unit: the median true depth of frame 0 in metres.
  const double median_m = MedianDepthM(DepthMm(frames[0]));
  const Rigid3d world_from_first = WorldFromCam(frames[0]);
  double metres_per_unit = 0.0;
  for (size_t f = 0; f < frames.size(); ++f) {
    const FramePrediction& frame = prediction.frames[f];
    EXPECT_EQ(frame.keyframe_index, 10 + static_cast<int>(f));
    EXPECT_EQ(frame.image_name, keyframes[f].image_name);
    EXPECT_EQ(frame.timestamp_s, keyframes[f].timestamp_s);
    ASSERT_EQ(frame.width(), kGridWidth);
    ASSERT_EQ(frame.height(), kGridHeight);
    // The true camera on the grid, principal point at the grid centre.
    const double sx = static_cast<double>(kGridWidth) / kImageWidth;
    const double sy = static_cast<double>(kGridHeight) / kImageHeight;
    EXPECT_NEAR(frame.intrinsics(0, 0), kFocalPx * sx, 1e-9);
    EXPECT_NEAR(frame.intrinsics(1, 1), kFocalPx * sy, 1e-9);
    EXPECT_NEAR(frame.intrinsics(0, 2), kGridWidth / 2.0, 1e-9);
    EXPECT_NEAR(frame.intrinsics(1, 2), kGridHeight / 2.0, 1e-9);
    EXPECT_EQ(frame.intrinsics(0, 1), 0.0);

    // Pose relative to frame 0: the true rotation exactly, the true
    // translation divided by one scale shared by all frames.
    const Rigid3d cam_from_first =
        WorldFromCam(frames[f]).inverse() * world_from_first;
    EXPECT_LT((frame.cam_from_world.linear() - cam_from_first.linear())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-8)
        << "frame " << f;
    if (f == 0) {
      EXPECT_LT(frame.cam_from_world.translation().norm(), 1e-12);
    } else {
      const double ratio = cam_from_first.translation().norm() /
                           frame.cam_from_world.translation().norm();
      if (f == 1) metres_per_unit = ratio;
      EXPECT_NEAR(ratio, metres_per_unit, 1e-7 * metres_per_unit);
      EXPECT_LT((frame.cam_from_world.translation() * metres_per_unit -
                 cam_from_first.translation())
                    .norm(),
                1e-7);
    }
  }
  // The resampled grid median is the original median within a little.
  EXPECT_NEAR(metres_per_unit, median_m, 0.02 * median_m);

  // Depth: wherever the true depth is smooth around the grid pixel's
  // position in the image, predicted depth x scale is the true depth.
  for (size_t f = 0; f < frames.size(); ++f) {
    const FramePrediction& frame = prediction.frames[f];
    const cv::Mat depth_mm = DepthMm(frames[f]);
    int checked = 0;
    int agreeing = 0;
    for (int v = 0; v < kGridHeight; v += 7) {
      for (int u = 0; u < kGridWidth; u += 7) {
        // Grid camera -> image camera: same rays, centres at both.
        const double x = (u - kGridWidth / 2.0) * kImageWidth / kGridWidth +
                         kImageWidth / 2.0;
        const double y = (v - kGridHeight / 2.0) * kImageHeight / kGridHeight +
                         kImageHeight / 2.0;
        const int x0 = static_cast<int>(std::floor(x));
        const int y0 = static_cast<int>(std::floor(y));
        if (x0 < 0 || y0 < 0 || x0 + 1 >= kImageWidth ||
            y0 + 1 >= kImageHeight) {
          continue;
        }
        double low = 1e9, high = 0.0;
        bool valid = true;
        for (int dy = 0; dy < 2; ++dy) {
          for (int dx = 0; dx < 2; ++dx) {
            const uint16_t mm = depth_mm.at<uint16_t>(y0 + dy, x0 + dx);
            valid = valid && ValidMm(mm);
            low = std::min(low, mm / 1000.0);
            high = std::max(high, mm / 1000.0);
          }
        }
        if (!valid || high > 1.005 * low) continue;
        ++checked;
        const double predicted_m = frame.depth(v, u) * metres_per_unit;
        if (predicted_m >= 0.99 * low && predicted_m <= 1.01 * high) ++agreeing;
      }
    }
    EXPECT_GT(checked, 500) << "frame " << f;
    EXPECT_GE(agreeing, checked * 0.99) << "frame " << f;
  }
}

TEST(SimPredictor, UnknownImageIsAnInputErrorNamingIt) {
  SimSubmapPredictor predictor(NoiseFree());
  KeyframeImage stranger = Keyframe(0, 0);
  stranger.path = "/elsewhere/holiday-photo.jpg";
  const KeyframeImage first = Keyframe(0, 0);
  try {
    predictor.PredictSubmap({&first, &stranger}, 0, false, nullptr);
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("holiday-photo.jpg"),
              std::string::npos)
        << error.what();
  }
  EXPECT_THROW(predictor.MatchScore(first, stranger, nullptr), InputError);
}

// A video made from every 3rd dataset frame: its frame N is dataset frame 3N.
TEST(SimPredictor, VideoFramesMapToDatasetFramesByIndexAndStep) {
  SimPredictorOptions options = NoiseFree();
  options.video_frame_step = 3;
  SimSubmapPredictor predictor(options);
  KeyframeImage frame;
  frame.image_name = "frame_000007.png";
  frame.path = "/out/frames/frame_000007.png";
  EXPECT_EQ(predictor.SequenceFrame(frame), 21);
  frame.image_name = "frame_000200.png";  // dataset frame 600 of 400
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { predictor.SequenceFrame(frame); }),
      "frame_000200.png"));
  options.video_frame_step = -1;
  std::string why;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("video_frame_step"), std::string::npos) << why;
}

TEST(SimPredictor, MatchScoreIsASymmetricOverlap) {
  SimSubmapPredictor predictor(NoiseFree());
  const KeyframeImage a = Keyframe(0, 0);
  const KeyframeImage near = Keyframe(5, 1);
  const KeyframeImage far = Keyframe(300, 2);
  EXPECT_DOUBLE_EQ(predictor.MatchScore(a, a, nullptr), 1.0);
  const double alpha_near = predictor.MatchScore(a, near, nullptr);
  EXPECT_DOUBLE_EQ(alpha_near, predictor.MatchScore(near, a, nullptr));
  EXPECT_GT(alpha_near, 0.5);
  EXPECT_LE(alpha_near, 1.0);
  // Frame 300 looks elsewhere in the kitchen: 2 m and more from frame 0.
  const double distance_m =
      (WorldFromCam(300).translation() - WorldFromCam(0).translation()).norm();
  const double alpha_far = predictor.MatchScore(a, far, nullptr);
  EXPECT_GE(alpha_far, 0.0);
  EXPECT_LT(alpha_far, alpha_near) << "distance " << distance_m << " m";
}

TEST(SimPredictor, DescriptorsAreTrueCentresAndAxes) {
  SimPredictorOptions options = NoiseFree();
  options.descriptor_position_scale_m = 0.25;
  options.descriptor_axis_scale = 2.0;
  SimSubmapPredictor predictor(options);
  SimDescriptorExtractor extractor(predictor);
  EXPECT_EQ(extractor.dimension(), 6);
  const KeyframeImage a = Keyframe(0, 0);
  const KeyframeImage b = Keyframe(150, 1);
  const DescriptorMatrix descriptors = extractor.Extract({&a, &b});
  ASSERT_EQ(descriptors.rows(), 2);
  ASSERT_EQ(descriptors.cols(), 6);
  const int frames[] = {0, 150};
  for (int row = 0; row < 2; ++row) {
    const Rigid3d pose = WorldFromCam(frames[row]);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(descriptors(row, i), pose.translation()(i) / 0.25, 1e-5);
      EXPECT_NEAR(descriptors(row, 3 + i), pose.linear()(i, 2) / 2.0, 1e-6);
    }
  }
}

TEST(SimPredictor, OptionsCheck) {
  std::string why;
  EXPECT_TRUE(NoiseFree().Check(&why)) << why;
  SimPredictorOptions options = NoiseFree();
  options.dataset_path.clear();
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("dataset"), std::string::npos) << why;
  options = NoiseFree();
  options.overlap_stride_px = 0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("overlap_stride_px"), std::string::npos) << why;
  options = NoiseFree();
  options.descriptor_axis_scale = 0.0;
  EXPECT_FALSE(options.Check(&why));
  options = NoiseFree();
  options.descriptor_position_scale_m = std::nan("");
  EXPECT_FALSE(options.Check(&why));
  options = NoiseFree();
  options.noise.depth_pixel_log_sigma = -1.0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("noise"), std::string::npos) << why;
  // The constructor refuses bad options with an InputError.
  options = NoiseFree();
  options.overlap_stride_px = 0;
  EXPECT_THROW(SimSubmapPredictor{options}, InputError);
  options = NoiseFree();
  options.dataset_path = testing::MakeTempDir("sim_predictor_empty");
  EXPECT_THROW(SimSubmapPredictor{options}, InputError);
}

}  // namespace
}  // namespace vggt_slam
