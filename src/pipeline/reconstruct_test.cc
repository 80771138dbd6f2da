#include "vggt_slam/pipeline/reconstruct.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vggt_slam/io/network_grid.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// What an InputError thrown by `call` says ("" when nothing is thrown).
template <typename Call>
std::string InputErrorOf(Call call) {
  try {
    call();
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(ParseCameraModel, NamesAndErrors) {
  EXPECT_EQ(ParseCameraModel("auto"), CameraModel::kAuto);
  EXPECT_EQ(ParseCameraModel("known"), CameraModel::kKnown);
  EXPECT_STREQ(CameraModelName(CameraModel::kAuto), "auto");
  EXPECT_STREQ(CameraModelName(CameraModel::kKnown), "known");
  for (const char* bad : {"", "Known", "pinhole", "auto "}) {
    const std::string error = InputErrorOf([&] { ParseCameraModel(bad); });
    EXPECT_TRUE(Contains(error, "--camera_model")) << bad << ": " << error;
    EXPECT_TRUE(Contains(error, "auto, known")) << error;
  }
}

TEST(ParsePredictorKind, NamesAndErrors) {
  EXPECT_EQ(ParsePredictorKind("vggt"), PredictorKind::kVggt);
  EXPECT_EQ(ParsePredictorKind("sim"), PredictorKind::kSim);
  EXPECT_STREQ(PredictorKindName(PredictorKind::kVggt), "vggt");
  EXPECT_STREQ(PredictorKindName(PredictorKind::kSim), "sim");
  for (const char* bad : {"", "VGGT", "simulator"}) {
    const std::string error = InputErrorOf([&] { ParsePredictorKind(bad); });
    EXPECT_TRUE(Contains(error, "--predictor")) << bad << ": " << error;
    EXPECT_TRUE(Contains(error, "vggt, sim")) << error;
  }
}

TEST(ParseIntrinsics, FourFiniteNumbersWithPositiveFocals) {
  const std::array<double, 4> k = ParseIntrinsics("585,586.5,320,240.25");
  EXPECT_EQ(k, (std::array<double, 4>{585.0, 586.5, 320.0, 240.25}));
  // Spaces around the numbers, and a principal point outside the image
  // (off-centre crops have one) are fine.
  EXPECT_EQ(ParseIntrinsics(" 500 , 500 ,-3, 1e3 "),
            (std::array<double, 4>{500.0, 500.0, -3.0, 1000.0}));
  for (const char* bad : {"",
                          "585,585,320",
                          "585,585,320,240,1",
                          "0,585,320,240",
                          "585,-585,320,240",
                          "nan,585,320,240",
                          "585,585,inf,240",
                          "fx,fy,cx,cy",
                          "585;585;320;240",
                          "585,585,,240"}) {
    const std::string error = InputErrorOf([&] { ParseIntrinsics(bad); });
    EXPECT_TRUE(Contains(error, "--intrinsics")) << "'" << bad << "'";
    EXPECT_TRUE(Contains(error, std::string("'") + bad + "'")) << error;
  }
}

ReconstructOptions ValidOptions() {
  ReconstructOptions options;
  options.image_path = "images";
  options.output_path = "out";
  return options;
}

TEST(ReconstructOptions, DefaultsWithFoldersAreValid) {
  std::string why = "unset";
  EXPECT_TRUE(ValidOptions().Check(&why)) << why;
  EXPECT_EQ(why, "");
  // METHOD.md defaults.
  const ReconstructOptions options;
  EXPECT_EQ(options.submap_size, 16);
  EXPECT_EQ(options.match_threshold, 0.85);
  EXPECT_EQ(options.match_layer, 22);
  EXPECT_EQ(options.retrieval.max_loops, 1);
  EXPECT_EQ(options.retrieval.lc_threshold, 0.95);
  EXPECT_EQ(options.camera_model, CameraModel::kAuto);
}

TEST(ReconstructOptions, CheckRejectionsNameTheOption) {
  struct Case {
    const char* expected;  // in the reason
    void (*change)(ReconstructOptions*);
  };
  const Case cases[] = {
      {"--image_path", [](ReconstructOptions* o) { o->image_path.clear(); }},
      {"--output_path", [](ReconstructOptions* o) { o->output_path.clear(); }},
      {"--image_stride",
       [](ReconstructOptions* o) { o->input.image_stride = 0; }},
      {"--max_image_count",
       [](ReconstructOptions* o) { o->input.max_image_count = -1; }},
      {"conf_threshold_percent",
       [](ReconstructOptions* o) { o->backend.conf_threshold_percent = 101; }},
      {"max_loops", [](ReconstructOptions* o) { o->retrieval.max_loops = -1; }},
      {"lc_threshold",
       [](ReconstructOptions* o) { o->retrieval.lc_threshold = 0.0; }},
      {"--submap_size", [](ReconstructOptions* o) { o->submap_size = 0; }},
      {"--match_threshold",
       [](ReconstructOptions* o) { o->match_threshold = -0.01; }},
      {"--match_threshold",
       [](ReconstructOptions* o) { o->match_threshold = std::nan(""); }},
      {"--match_threshold",
       [](ReconstructOptions* o) {
         o->match_threshold = std::numeric_limits<double>::infinity();
       }},
      {"--match_layer", [](ReconstructOptions* o) { o->match_layer = -1; }},
      {"--intrinsics",
       [](ReconstructOptions* o) { o->camera_model = CameraModel::kKnown; }},
      {"dataset",
       [](ReconstructOptions* o) { o->predictor = PredictorKind::kSim; }},
  };
  for (const Case& test : cases) {
    ReconstructOptions options = ValidOptions();
    test.change(&options);
    std::string why;
    EXPECT_FALSE(options.Check(&why)) << test.expected;
    EXPECT_TRUE(Contains(why, test.expected))
        << "expected '" << test.expected << "' in: " << why;
  }
  // Known intrinsics with focal lengths and a simulator with a dataset pass.
  ReconstructOptions options = ValidOptions();
  options.camera_model = CameraModel::kKnown;
  options.intrinsics = {585, 585, 320, 240};
  options.predictor = PredictorKind::kSim;
  options.sim.dataset_path = "dataset";
  std::string why;
  EXPECT_TRUE(options.Check(&why)) << why;
  // Reconstruct and RunReconstruction refuse bad options before anything.
  options.submap_size = 0;
  EXPECT_TRUE(
      Contains(InputErrorOf([&] { Reconstruct(options); }), "--submap_size"));
}

FramePrediction CleanFrame(int width, int height, double x) {
  FramePrediction frame;
  frame.depth = ImageF::Constant(height, width, 2.0f);
  frame.confidence = ImageF::Constant(height, width, 5.0f);
  frame.intrinsics << 300, 0, width / 2.0, 0, 310, height / 2.0, 0, 0, 1;
  frame.cam_from_world.translation() = Eigen::Vector3d(x, 0, 0);
  return frame;
}

TEST(RepairPrediction, CleanPredictionIsUntouched) {
  SubmapPrediction submap;
  submap.frames = {CleanFrame(8, 6, 0.0), CleanFrame(8, 6, 1.0)};
  const SubmapPrediction before = submap;
  std::vector<std::string> fallbacks;
  RepairPrediction(&submap, &fallbacks);
  EXPECT_TRUE(fallbacks.empty());
  for (size_t f = 0; f < 2; ++f) {
    EXPECT_TRUE(submap.frames[f].depth == before.frames[f].depth);
    EXPECT_TRUE(submap.frames[f].confidence == before.frames[f].confidence);
    EXPECT_TRUE(submap.frames[f].intrinsics == before.frames[f].intrinsics);
    EXPECT_TRUE(submap.frames[f].cam_from_world.matrix() ==
                before.frames[f].cam_from_world.matrix());
  }
}

TEST(RepairPrediction, NonFiniteValuesAreReplacedAndReported) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  SubmapPrediction submap;
  submap.frames = {CleanFrame(8, 6, 0.0),
                   CleanFrame(8, 6, 1.0),
                   CleanFrame(8, 6, 2.0),
                   CleanFrame(8, 6, 3.0)};
  // Frame 0: two bad depths, one bad confidence, and a non-finite pose.
  submap.frames[0].depth(1, 2) = nan;
  submap.frames[0].depth(5, 7) = -inf;
  submap.frames[0].confidence(0, 0) = inf;
  submap.frames[0].cam_from_world.translation().x() = nan;
  // Frame 1: a negative focal length; frame 2: a NaN principal point and a
  // NaN rotation; frame 3: fine.
  submap.frames[1].intrinsics(1, 1) = -310;
  submap.frames[2].intrinsics(0, 2) = nan;
  submap.frames[2].cam_from_world.linear()(0, 1) = nan;
  std::vector<std::string> fallbacks;
  RepairPrediction(&submap, &fallbacks);

  const FramePrediction& f0 = submap.frames[0];
  for (const auto& [v, u] : {std::pair{1, 2}, {5, 7}, {0, 0}}) {
    EXPECT_EQ(f0.depth(v, u), 0.0f) << v << "," << u;
    EXPECT_EQ(f0.confidence(v, u), 0.0f) << v << "," << u;
  }
  // Every other pixel is unchanged.
  EXPECT_EQ((f0.depth.array() == 2.0f).count(), 8 * 6 - 3);
  EXPECT_EQ((f0.confidence.array() == 5.0f).count(), 8 * 6 - 3);
  EXPECT_TRUE(f0.cam_from_world.matrix().isIdentity(0.0));

  // Grid width as the focal length, principal point at the centre.
  Eigen::Matrix3d fallback_k;
  fallback_k << 8, 0, 4, 0, 8, 3, 0, 0, 1;
  EXPECT_TRUE(submap.frames[1].intrinsics == fallback_k);
  EXPECT_TRUE(submap.frames[2].intrinsics == fallback_k);
  // Frame 2 takes frame 1's pose; frame 1 and 3 keep theirs.
  EXPECT_EQ(submap.frames[2].cam_from_world.translation().x(), 1.0);
  EXPECT_EQ(submap.frames[1].cam_from_world.translation().x(), 1.0);
  EXPECT_EQ(submap.frames[3].cam_from_world.translation().x(), 3.0);
  EXPECT_TRUE(submap.frames[3].intrinsics == CleanFrame(8, 6, 3).intrinsics);

  ASSERT_EQ(fallbacks.size(), 3u);
  EXPECT_TRUE(Contains(fallbacks[0], "3 pixels")) << fallbacks[0];
  EXPECT_TRUE(Contains(fallbacks[1], "frames 1,2")) << fallbacks[1];
  EXPECT_TRUE(Contains(fallbacks[2], "frames 0,2")) << fallbacks[2];
  // Repairing again finds nothing.
  std::vector<std::string> again;
  RepairPrediction(&submap, &again);
  EXPECT_TRUE(again.empty());
}

TEST(KnownIntrinsicsOnGrid, LandscapeResizeByHand) {
  // 640x480 -> width 518: scale 518 / 640 = 0.809375 both ways before
  // rounding, height 388.5 -> 392 (28 x 14), no crop. VGGT's pixel centres
  // are at integers, COLMAP's at +0.5: c_grid = c * s - 0.5.
  const Eigen::Matrix3d k =
      KnownIntrinsicsOnGrid({585.0, 590.0, 320.5, 240.5}, 640, 480, 518, 392);
  EXPECT_NEAR(k(0, 0), 585.0 * 518 / 640, 1e-12);
  EXPECT_NEAR(k(1, 1), 590.0 * 392 / 480, 1e-12);
  EXPECT_NEAR(k(0, 2), 320.5 * 518 / 640 - 0.5, 1e-12);
  EXPECT_NEAR(k(1, 2), 240.5 * 392 / 480 - 0.5, 1e-12);
  EXPECT_EQ(k(0, 1), 0.0);
  EXPECT_EQ(k(2, 0), 0.0);
  EXPECT_EQ(k(2, 1), 0.0);
  EXPECT_EQ(k(2, 2), 1.0);
}

TEST(KnownIntrinsicsOnGrid, PortraitCropByHand) {
  // 480x640 -> width 518, height 640 * 518 / 480 = 690.67 -> 686 (49 x 14),
  // then (686 - 518) / 2 = 84 rows cropped above.
  const Eigen::Matrix3d k =
      KnownIntrinsicsOnGrid({500.0, 500.0, 240.0, 320.0}, 480, 640, 518, 518);
  EXPECT_NEAR(k(0, 0), 500.0 * 518 / 480, 1e-12);
  EXPECT_NEAR(k(1, 1), 500.0 * 686 / 640, 1e-12);
  EXPECT_NEAR(k(0, 2), 240.0 * 518 / 480 - 0.5, 1e-12);
  EXPECT_NEAR(k(1, 2), 320.0 * 686 / 640 - 0.5 - 84, 1e-12);
}

TEST(KnownIntrinsicsOnGrid, ProjectsWhereTheOriginalCameraDoes) {
  // A point seen by the original camera (COLMAP convention) and by the grid
  // camera lands on the same image point through the grid mapping.
  const std::array<double, 4> original = {585.0, 585.0, 318.0, 243.0};
  for (const auto& [w, h, gw, gh] : {std::array{640, 480, 518, 392},
                                     std::array{480, 640, 518, 518},
                                     std::array{640, 480, 640, 480}}) {
    const Eigen::Matrix3d k = KnownIntrinsicsOnGrid(original, w, h, gw, gh);
    const NetworkGridMapping mapping =
        ComputeNetworkGridMapping(w, h, gw, gh, "test");
    for (const Eigen::Vector3d& point :
         {Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(-1.0, 0.7, 3.5)}) {
      const Eigen::Vector2d in_original(
          original[0] * point.x() / point.z() + original[2],
          original[1] * point.y() / point.z() + original[3]);
      const Eigen::Vector2d on_grid = (k * point).hnormalized();
      EXPECT_LT((mapping.GridToOriginal(on_grid) - in_original).norm(), 1e-9)
          << w << "x" << h << " -> " << gw << "x" << gh;
    }
  }
}

TEST(KnownIntrinsicsOnGrid, GridThatIsNotTheNetworksIsAnInputError) {
  const std::string error = InputErrorOf([] {
    KnownIntrinsicsOnGrid({585, 585, 320, 240}, 640, 480, 518, 400);
  });
  EXPECT_TRUE(Contains(error, "--intrinsics")) << error;
}

}  // namespace
}  // namespace vggt_slam
