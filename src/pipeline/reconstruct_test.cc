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

// Counts the calls through the predictor interface: each one is one pass
// through the network (the simulator here). It also checks each loop pair's
// alpha against a separate MatchScore of the same pair (not counted).
class CountingPredictor : public SubmapPredictor {
 public:
  explicit CountingPredictor(SubmapPredictor& inner) : inner_(inner) {}
  std::string Describe() const override { return inner_.Describe(); }
  SubmapPrediction PredictSubmap(
      const std::vector<const KeyframeImage*>& frames,
      int submap_index,
      bool is_loop_closure,
      PredictorTiming* timing) override {
    ++submap_passes;
    return inner_.PredictSubmap(frames, submap_index, is_loop_closure, timing);
  }
  double MatchScore(const KeyframeImage& query,
                    const KeyframeImage& retrieved,
                    PredictorTiming* timing) override {
    ++match_passes;
    return inner_.MatchScore(query, retrieved, timing);
  }
  LoopPairPrediction PredictLoopPair(const KeyframeImage& query,
                                     const KeyframeImage& retrieved,
                                     int submap_index,
                                     PredictorTiming* timing) override {
    ++loop_pair_passes;
    LoopPairPrediction pair =
        inner_.PredictLoopPair(query, retrieved, submap_index, timing);
    EXPECT_EQ(pair.alpha, inner_.MatchScore(query, retrieved, nullptr));
    EXPECT_TRUE(pair.submap.is_loop_closure);
    EXPECT_EQ(pair.submap.frames.size(), 2u);
    return pair;
  }

  int submap_passes = 0;
  int match_passes = 0;
  int loop_pair_passes = 0;

 private:
  SubmapPredictor& inner_;
};

// 7-Scenes redkitchen frames 0-399 with the simulator: small submaps so that
// the revisit of the start (frames ~250-300) lies beyond the excluded
// previous submap; the simulator's alpha is the true view overlap.
ReconstructOptions SimLoopOptions(const std::string& label) {
  const std::filesystem::path data =
      testing::SharedPath("data/sevenscenes_redkitchen");
  ReconstructOptions options;
  options.image_path = testing::MakeTempDir(label + "_in");
  for (int frame = 0; frame < 400; ++frame) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", frame);
    std::filesystem::create_symlink(data / name, options.image_path / name);
  }
  options.output_path = testing::MakeTempDir(label + "_out");
  options.exports.overwrite = true;
  options.predictor = PredictorKind::kSim;
  options.sim.dataset_path = data;
  options.submap_size = 6;
  options.retrieval.max_loops = 3;
  options.match_threshold = 0.3;
  return options;
}

nlohmann::json ReadReport(const std::filesystem::path& output) {
  std::ifstream in(output / "report.json");
  return nlohmann::json::parse(in);
}

// Acceptance (issue 11): one pass per verified loop. Every loop candidate
// gets exactly one PredictLoopPair, which gives both its prediction and its
// alpha; no separate MatchScore pass.
TEST(ReconstructLoops, OnePredictorPassPerVerifiedLoop) {
  const ReconstructOptions options = SimLoopOptions("one_pass");
  SimSubmapPredictor sim(options.sim);
  SimDescriptorExtractor truth(sim);
  CountingPredictor counting(sim);
  const ReconstructResult result =
      RunReconstruction(options, counting, &truth, "");
  ASSERT_FALSE(result.loops.empty());
  EXPECT_GE(result.num_loops_accepted, 1);
  EXPECT_EQ(counting.loop_pair_passes, static_cast<int>(result.loops.size()));
  EXPECT_EQ(counting.match_passes, 0);
  EXPECT_EQ(counting.submap_passes, result.num_submaps);
  for (const LoopAttempt& loop : result.loops) {
    EXPECT_EQ(loop.accepted, loop.alpha >= options.match_threshold)
        << loop.outcome;
  }
}

// --lc_rerank_topk 3: per submap up to 3 candidates are scored, the one with
// the largest alpha (if it passes the threshold) is kept, and report.json
// lists every candidate with its distance and alpha.
TEST(ReconstructLoops, RerankingKeepsTheBestScoredCandidate) {
  ReconstructOptions options = SimLoopOptions("rerank");
  options.retrieval.max_loops = 1;
  options.lc_rerank_topk = 3;
  SimSubmapPredictor sim(options.sim);
  SimDescriptorExtractor truth(sim);
  CountingPredictor counting(sim);
  const ReconstructResult result =
      RunReconstruction(options, counting, &truth, "");
  EXPECT_EQ(counting.loop_pair_passes, static_cast<int>(result.loops.size()));
  EXPECT_EQ(counting.match_passes, 0);
  std::map<int, std::vector<const LoopAttempt*>> by_submap;
  for (const LoopAttempt& loop : result.loops) {
    by_submap[loop.query_submap].push_back(&loop);
  }
  bool reranked = false;
  for (const auto& [submap, loops] : by_submap) {
    ASSERT_LE(loops.size(), 3u) << "submap " << submap;
    if (loops.size() > 1) reranked = true;
    double best = -1.0;
    for (const LoopAttempt* loop : loops) best = std::max(best, loop->alpha);
    int accepted = 0;
    for (size_t i = 0; i < loops.size(); ++i) {
      const LoopAttempt& loop = *loops[i];
      if (i > 0) {
        EXPECT_GE(loop.distance, loops[i - 1]->distance);
      }
      if (loop.accepted) {
        ++accepted;
        EXPECT_EQ(loop.alpha, best) << "submap " << submap;
      } else if (loop.alpha >= options.match_threshold) {
        EXPECT_TRUE(Contains(loop.outcome, "re-ranked")) << loop.outcome;
      }
    }
    EXPECT_LE(accepted, 1) << "submap " << submap;
    EXPECT_EQ(accepted, best >= options.match_threshold ? 1 : 0);
  }
  EXPECT_TRUE(reranked) << "no submap had more than one candidate";
  EXPECT_GE(result.num_loops_accepted, 1);
  const nlohmann::json report = ReadReport(options.output_path);
  EXPECT_EQ(report["options"]["lc_rerank_topk"], 3);
  EXPECT_EQ(report["options"]["match_formula"], "released");
  const nlohmann::json& listed = report["loops"];
  ASSERT_EQ(listed.size(), result.loops.size());
  for (size_t i = 0; i < listed.size(); ++i) {
    EXPECT_EQ(listed[i]["distance"].get<double>(), result.loops[i].distance);
    EXPECT_EQ(listed[i]["alpha"].get<double>(), result.loops[i].alpha);
    EXPECT_EQ(listed[i]["outcome"].get<std::string>(), result.loops[i].outcome);
  }
}

}  // namespace
}  // namespace vggt_slam
