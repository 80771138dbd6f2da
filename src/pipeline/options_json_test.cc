#include "vggt_slam/pipeline/options_json.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <utility>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
using nlohmann::json;

// The number of fields of an aggregate, counted by the compiler: the
// largest N for which T{x1, ..., xN} compiles with x convertible to
// anything (no brace elision happens, since every member accepts x as it
// is). So a field added to a struct but not to its JSON list fails below.
struct AnyField {
  template <class T>
  operator T() const;  // declared only: used in unevaluated contexts
};

template <class T, class... Args>
constexpr auto BraceConstructible(int)
    -> decltype(T{std::declval<Args>()...}, true) {
  return true;
}
template <class T, class... Args>
constexpr bool BraceConstructible(...) {
  return false;
}
template <class T, size_t... I>
constexpr bool BraceConstructibleWith(std::index_sequence<I...>) {
  return BraceConstructible<T, decltype((void)I, AnyField{})...>(0);
}
template <class T, size_t N = 0>
constexpr size_t FieldCount() {
  if constexpr (BraceConstructibleWith<T>(std::make_index_sequence<N + 1>{})) {
    return FieldCount<T, N + 1>();
  } else {
    return N;
  }
}

struct ThreeFields {
  int a = 0;
  std::string b;
  ImageInputOptions c;
};
static_assert(FieldCount<ThreeFields>() == 3, "the counter itself");

template <class Options>
void ExpectEveryField(const char* name) {
  SCOPED_TRACE(name);
  const Options defaults;
  const json written = ToJson(defaults);
  ASSERT_TRUE(written.is_object());
  EXPECT_EQ(written.size(), FieldCount<Options>());
}

TEST(OptionsJsonTest, EveryStructWritesEveryField) {
  ExpectEveryField<ImageInputOptions>("ImageInputOptions");
  ExpectEveryField<KeyframeSelectorOptions>("KeyframeSelectorOptions");
  ExpectEveryField<AlignmentOptions>("AlignmentOptions");
  ExpectEveryField<SolverOptions>("SolverOptions");
  ExpectEveryField<BackendOptions>("BackendOptions");
  ExpectEveryField<RetrievalOptions>("RetrievalOptions");
  ExpectEveryField<NormalEstimationOptions>("NormalEstimationOptions");
  ExpectEveryField<ExportOptions>("ExportOptions");
  ExpectEveryField<VggtOptions>("VggtOptions");
  ExpectEveryField<SimNoiseOptions>("SimNoiseOptions");
  ExpectEveryField<SimPredictorOptions>("SimPredictorOptions");
  ExpectEveryField<MotionKeyframeOptions>("MotionKeyframeOptions");
  ExpectEveryField<LoopSearchOptions>("LoopSearchOptions");
  ExpectEveryField<SubmapSimulatorOptions>("SubmapSimulatorOptions");
  ExpectEveryField<RoomOptions>("RoomOptions");
  ExpectEveryField<ReconstructOptions>("ReconstructOptions");
  ExpectEveryField<SimulateOptions>("SimulateOptions");
}

TEST(OptionsJsonTest, NestedStructsAreNestedObjectsWithEnumNames) {
  const json written = ToJson(ReconstructOptions{});
  EXPECT_EQ(written.at("backend").at("alignment").at("method"), "calib-scale");
  EXPECT_EQ(written.at("backend").at("solver").size(),
            FieldCount<SolverOptions>());
  EXPECT_EQ(written.at("vggt").at("precision"), "auto");
  EXPECT_EQ(written.at("exports").at("output_type"), "BIN");
  EXPECT_EQ(written.at("sim").at("noise").at("preset"), "none");
  EXPECT_EQ(written.at("keyframes").at("min_disparity_px"), 50.0);
}

// Every field away from its default, so that a field read back into the
// wrong place or not at all shows.
ReconstructOptions NonDefaultReconstructOptions() {
  ReconstructOptions options;
  options.image_path = "/data/images";
  options.output_path = "/data/out";
  options.video_path = "/data/walk.mp4";
  options.input.image_stride = 3;
  options.input.video_fps_stride = 2;
  options.input.max_image_count = 40;
  options.keyframes.min_disparity_px = 33.5;
  options.keyframes.lk_epsilon = 0.02;
  options.submap_size = 9;
  options.backend.alignment.method = AlignmentMethod::kSl4Points;
  options.backend.alignment.degenerate_policy = DegeneratePolicy::kUseEstimate;
  options.backend.alignment.seed = 18446744073709551557ull;
  options.backend.basis = Sl4Basis::kLegacy;
  options.backend.chart = BetweenChart::kLog;
  options.backend.jacobians = JacobianMode::kAutoDiff;
  options.backend.conf_threshold_percent = 12.5;
  options.backend.solver.restrict_to_cycles = false;
  options.backend.solver.initial_lambda = 3e-4;
  options.retrieval.lc_threshold = 0.8;
  options.retrieval.approximate_checks = 64;
  options.match_threshold = 0.7;
  options.match_layer = 5;
  options.match_formula = MatchFormula::kPaper;
  options.lc_rerank_topk = 4;
  options.export_loop_plots = true;
  options.camera_model = CameraModel::kKnown;
  options.intrinsics = {525.0, 524.5, 319.5, 239.5};
  options.exports.output_type = ColmapFormat::kText;
  options.exports.trajectory_format = TrajectoryFormat::kKitti;
  options.exports.normals.step_px = 4;
  options.resume = true;
  options.predictor = PredictorKind::kSim;
  options.vggt.model_path = "/models/vggt.safetensors";
  options.vggt.device = ComputeDevice::kCuda;
  options.vggt.precision = Precision::kBf16;
  options.vggt.heads_precision = HeadPrecision::kCompute;
  options.vggt.num_threads = 2;
  options.retrieval_model_path = "/models/salad.ckpt";
  options.salad_input = SaladInput::kOriginal;
  options.sim.dataset_path = "/data/7scenes";
  options.sim.dataset_format = DatasetFormat::kTum;
  options.sim.noise = SimNoiseOptions::Vggt();
  options.sim.seed = 7;
  options.semantic_model_path = "/models/PE-Core-L14-336.pt";
  options.semantic_model_config = "/models/pe-core-l14-336.json";
  return options;
}

TEST(OptionsJsonTest, ReconstructOptionsRoundTrip) {
  const json written = ToJson(NonDefaultReconstructOptions());
  const ReconstructOptions read = ReconstructOptionsFromJson(written, "test");
  EXPECT_EQ(ToJson(read), written);
  EXPECT_EQ(read.backend.alignment.seed, 18446744073709551557ull);
  EXPECT_EQ(read.image_path, "/data/images");
  EXPECT_EQ(read.video_path, "/data/walk.mp4");
  EXPECT_EQ(read.input.video_fps_stride, 2);
  EXPECT_EQ(read.sim.noise.preset, "vggt");
}

TEST(OptionsJsonTest, SimulateOptionsRoundTrip) {
  SimulateOptions options;
  options.trajectory_path = "/data/traj.txt";
  options.simulator.keyframe_rule = KeyframeRule::kMotion;
  options.simulator.disparity.max_corners = 77;
  options.room.seed = 5;
  options.trajectory_intrinsics(0, 1) = 0.25;
  options.backend.sigma = 0.2;
  options.loop_closures = false;
  const json written = ToJson(options);
  EXPECT_EQ(written.at("trajectory_intrinsics").at(0).at(1), 0.25);
  EXPECT_EQ(ToJson(SimulateOptionsFromJson(written, "test")), written);
}

TEST(OptionsJsonTest, MissingKeysKeepTheirDefaults) {
  const json partial = {{"submap_size", 4}, {"backend", {{"sigma", 0.5}}}};
  const ReconstructOptions read = ReconstructOptionsFromJson(partial, "x");
  EXPECT_EQ(read.submap_size, 4);
  EXPECT_EQ(read.backend.sigma, 0.5);
  EXPECT_EQ(read.backend.conf_threshold_percent,
            BackendOptions{}.conf_threshold_percent);
  EXPECT_EQ(read.match_layer, ReconstructOptions{}.match_layer);
}

std::string FromJsonError(const json& given) {
  try {
    ReconstructOptionsFromJson(given, "OUT/report.json");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(OptionsJsonTest, RefusesUnknownKeysWrongTypesAndUnknownNames) {
  EXPECT_EQ(FromJsonError({{"backend", {{"sigmaa", 1.0}}}}),
            "OUT/report.json: unknown option 'backend.sigmaa'");
  EXPECT_EQ(FromJsonError({{"submap_sise", 1}}),
            "OUT/report.json: unknown option 'submap_sise'");
  EXPECT_NE(FromJsonError({{"backend", 3}})
                .find("option 'backend' must be a "
                      "JSON object"),
            std::string::npos);
  EXPECT_NE(FromJsonError({{"submap_size", "sixteen"}}).find("OUT/report.json"),
            std::string::npos);
  const std::string bad_enum = FromJsonError({{"match_formula", "papers"}});
  EXPECT_NE(bad_enum.find("unknown MatchFormula \"papers\"; valid: released, "
                          "paper"),
            std::string::npos)
      << bad_enum;
  EXPECT_NE(FromJsonError(json::array()).find("must be a JSON object"),
            std::string::npos);
}

}  // namespace
}  // namespace vggt_slam
