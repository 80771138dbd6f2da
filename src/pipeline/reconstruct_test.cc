#include "vggt_slam/pipeline/reconstruct.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "vggt_slam/io/network_grid.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
using testing::Contains;
using testing::InputErrorOf;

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
  EXPECT_EQ(options.match_layer, 21);  // 0-based; the paper's "layer 22"
  EXPECT_EQ(options.match_formula, MatchFormula::kReleased);
  EXPECT_EQ(options.lc_rerank_topk, 1);
  EXPECT_EQ(options.salad_input, SaladInput::kVggtCrop);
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
      {"--image_path or --video_path must be exactly one given (got both)",
       [](ReconstructOptions* o) { o->video_path = "walk.mp4"; }},
      {"--image_stride",
       [](ReconstructOptions* o) { o->input.image_stride = 0; }},
      {"--image_stride",
       [](ReconstructOptions* o) {
         o->image_path.clear();
         o->video_path = "walk.mp4";
         o->input.image_stride = 2;
       }},
      {"--video_fps_stride",
       [](ReconstructOptions* o) { o->input.video_fps_stride = 2; }},
      {"--video_fps_stride",
       [](ReconstructOptions* o) {
         o->image_path.clear();
         o->video_path = "walk.mp4";
         o->input.video_fps_stride = 0;
       }},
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
      {"--lc_rerank_topk",
       [](ReconstructOptions* o) { o->lc_rerank_topk = 0; }},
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
  // A video with its own stride instead of the folder.
  options.image_path.clear();
  options.video_path = "walk.mp4";
  options.input.video_fps_stride = 3;
  EXPECT_TRUE(options.Check(&why)) << why;
  // Reconstruct and RunReconstruction refuse bad options before anything.
  options.submap_size = 0;
  EXPECT_TRUE(
      Contains(InputErrorOf([&] { Reconstruct(options); }), "--submap_size"));
}

}  // namespace
}  // namespace vggt_slam
