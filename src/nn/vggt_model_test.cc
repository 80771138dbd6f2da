// Parity of the VGGT network against fixtures (b)-(d) and (f) of
// ../shared/fixtures/vggt (tiny random-weight models with VGGT-1B's module
// tree, generated with the official code in float32), and the VGGT-1B module
// tree against the official parameter list.
#include "vggt_model.h"

#include <gtest/gtest.h>

#include <fstream>

#include "test_fixtures.h"
#include "vggt_slam/nn/match_score.h"
#include "vggt_slam/util/string.h"
#include "weights.h"

namespace vggt_slam::nn {
namespace {

using testing::FixtureTensor;
using testing::MaxAbsDiff;
using testing::MaxRelDiff;
using testing::OpenFixture;
using testing::RecordError;

// README tolerances for a float32 port.
constexpr double kTokenTolerance = 1e-4;
constexpr double kPoseTolerance = 1e-5;
constexpr double kDepthAbs = 2e-4, kDepthRel = 1e-4;
constexpr double kPointsAbs = 5e-4, kPointsRel = 1e-4;
constexpr double kConfTolerance = 5e-5;
constexpr double kExtrinsicTolerance = 1e-5, kIntrinsicTolerance = 1e-4;
constexpr double kQkTolerance = 1e-4;
constexpr double kGammaTolerance = 1e-5;

const VggtModel& TinyModel() {
  static const VggtModel* model = [] {
    auto* m =
        new VggtModel(LoadVggtConfig("models/configs/vggt-tiny-test.json"));
    LoadCheckpoint(m->params(),
                   OpenFixture("vggt_tiny.weights.safetensors"),
                   m->config().ignored_weight_prefixes,
                   m->config().name,
                   [](const ParamSlot&) { return Placement{}; });
    return m;
  }();
  return *model;
}

TEST(AggregatorParityTest, AllLayersAndDebugTensorsMatch) {
  c10::InferenceMode guard;
  const auto io = OpenFixture("aggregator_tiny.io.safetensors");
  AggregatorRun run;
  run.keep_all_layers = true;
  run.keep_debug = true;
  const AggregatorOutput out =
      TinyModel().aggregator().Forward(FixtureTensor(*io, "images"), run);
  EXPECT_EQ(out.patch_start_index,
            FixtureTensor(*io, "patch_start_idx").item<int64_t>());
  EXPECT_TRUE(at::equal(out.positions, FixtureTensor(*io, "dbg.pos")));
  EXPECT_LT(MaxAbsDiff(out.images_normalized,
                       FixtureTensor(*io, "dbg.images_normalized")),
            1e-6);
  EXPECT_LT(
      MaxAbsDiff(out.patch_tokens, FixtureTensor(*io, "dbg.patch_tokens")),
      kTokenTolerance);
  EXPECT_LT(MaxAbsDiff(out.tokens_block0_in,
                       FixtureTensor(*io, "dbg.tokens_block0_in")),
            kTokenTolerance);
  ASSERT_EQ(out.layers.size(), 24u);
  double worst = 0;
  for (int i = 0; i < 24; ++i) {
    const double error = MaxAbsDiff(
        out.layers[i],
        FixtureTensor(*io, "aggregated_tokens." + std::to_string(i)));
    EXPECT_LT(error, kTokenTolerance) << "layer " << i;
    worst = std::max(worst, error);
  }
  RecordError("aggregated_tokens_max_abs_error", worst);
}

// The heads fed with the stored aggregator outputs of fixture (c).
class HeadsParityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    io_ = OpenFixture("heads_tiny.io.safetensors");
    layers_.resize(24);
    for (int i : {4, 11, 17, 23}) {
      layers_[i] =
          FixtureTensor(*io_, "aggregated_tokens." + std::to_string(i));
    }
  }
  std::shared_ptr<const SafetensorsFile> io_;
  std::vector<at::Tensor> layers_;
};

TEST_F(HeadsParityTest, CameraHeadMatchesEveryIteration) {
  c10::InferenceMode guard;
  CameraHeadDebug debug;
  const std::vector<at::Tensor> poses =
      TinyModel().camera_head()->Forward(layers_[23], &debug);
  ASSERT_EQ(poses.size(), 4u);
  EXPECT_LT(MaxAbsDiff(debug.token_norm_out,
                       FixtureTensor(*io_, "dbg.camera.token_norm_out")),
            kTokenTolerance);
  double worst = 0;
  for (int i = 0; i < 4; ++i) {
    const std::string index = std::to_string(i);
    EXPECT_LT(MaxAbsDiff(debug.trunk_out[i],
                         FixtureTensor(*io_, "dbg.camera.trunk_out." + index)),
              kTokenTolerance);
    const double error =
        MaxAbsDiff(poses[i], FixtureTensor(*io_, "pose_enc_list." + index));
    EXPECT_LT(error, kPoseTolerance) << "iteration " << i;
    worst = std::max(worst, error);
  }
  RecordError("heads.pose_enc_max_abs_error", worst);
}

TEST_F(HeadsParityTest, DepthHeadMatchesStagesAndOutputs) {
  c10::InferenceMode guard;
  DptDebug debug;
  const DptOutput out =
      TinyModel().depth_head()->Forward(layers_, 56, 98, 5, 8, &debug);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT(MaxAbsDiff(debug.stage_resized[i],
                         FixtureTensor(*io_,
                                       "dbg.depth.stage" + std::to_string(i) +
                                           "_resized")),
              kTokenTolerance)
        << "stage " << i;
  }
  for (int i = 1; i <= 4; ++i) {
    EXPECT_LT(MaxAbsDiff(debug.refinenet_out.at(i),
                         FixtureTensor(*io_,
                                       "dbg.depth.refinenet" +
                                           std::to_string(i) + "_out")),
              kTokenTolerance)
        << "refinenet " << i;
  }
  EXPECT_LT(MaxAbsDiff(debug.output_conv1_out,
                       FixtureTensor(*io_, "dbg.depth.output_conv1_out")),
            kTokenTolerance);
  EXPECT_LT(MaxAbsDiff(debug.output_conv2_out,
                       FixtureTensor(*io_, "dbg.depth.output_conv2_out")),
            kTokenTolerance);
  const at::Tensor depth = FixtureTensor(*io_, "depth");
  const double abs_error = MaxAbsDiff(out.values, depth);
  EXPECT_LT(abs_error, kDepthAbs);
  EXPECT_LT(MaxRelDiff(out.values, depth, 0.0), kDepthRel);
  const double conf_error =
      MaxAbsDiff(out.confidence, FixtureTensor(*io_, "depth_conf"));
  EXPECT_LT(conf_error, kConfTolerance);
  RecordError("heads.depth_max_abs_error", abs_error);
  RecordError("heads.depth_conf_max_abs_error", conf_error);
}

TEST_F(HeadsParityTest, PointHeadMatchesAndFrameChunksAgree) {
  c10::InferenceMode guard;
  const DptHead& head = *TinyModel().point_head();
  const DptOutput out = head.Forward(layers_, 56, 98, 5, 8);
  const at::Tensor points = FixtureTensor(*io_, "world_points");
  const double abs_error = MaxAbsDiff(out.values, points);
  EXPECT_LT(abs_error, kPointsAbs);
  EXPECT_LT(MaxRelDiff(out.values, points), kPointsRel);
  EXPECT_LT(
      MaxAbsDiff(out.confidence, FixtureTensor(*io_, "world_points_conf")),
      kConfTolerance);
  RecordError("heads.world_points_max_abs_error", abs_error);
  // One frame per chunk gives the same result as all at once, up to the
  // convolutions' batch-size dependent summation order.
  const DptOutput chunked = head.Forward(layers_, 56, 98, 5, 1);
  EXPECT_LT(MaxRelDiff(chunked.values, out.values), 1e-5);
  EXPECT_LT(MaxAbsDiff(chunked.confidence, out.confidence), 1e-5);
}

TEST(VggtParityTest, FullForwardAndCameraConversionMatch) {
  c10::InferenceMode guard;
  const auto io = OpenFixture("vggt_tiny.io.safetensors");
  VggtRun run;
  run.points = true;
  const VggtPredictions out =
      TinyModel().Forward(FixtureTensor(*io, "images"), run);
  const double pose_error =
      MaxAbsDiff(out.pose_enc, FixtureTensor(*io, "pose_enc"));
  EXPECT_LT(pose_error, kPoseTolerance);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT(
        MaxAbsDiff(out.pose_enc_list[i],
                   FixtureTensor(*io, "pose_enc_list." + std::to_string(i))),
        kPoseTolerance);
  }
  const at::Tensor depth = FixtureTensor(*io, "depth");
  const double depth_error = MaxAbsDiff(out.depth, depth);
  EXPECT_LT(depth_error, kDepthAbs);
  EXPECT_LT(MaxRelDiff(out.depth, depth, 0.0), kDepthRel);
  EXPECT_LT(MaxAbsDiff(out.depth_conf, FixtureTensor(*io, "depth_conf")),
            kConfTolerance);
  const at::Tensor points = FixtureTensor(*io, "world_points");
  const double points_error = MaxAbsDiff(out.world_points, points);
  EXPECT_LT(points_error, kPointsAbs);
  EXPECT_LT(MaxRelDiff(out.world_points, points), kPointsRel);
  EXPECT_LT(MaxAbsDiff(out.world_points_conf,
                       FixtureTensor(*io, "world_points_conf")),
            kConfTolerance);
  const auto [extrinsic, intrinsic] =
      PoseEncodingToExtrinsicIntrinsic(out.pose_enc, 56, 98);
  const double extrinsic_error =
      MaxAbsDiff(extrinsic, FixtureTensor(*io, "extrinsic"));
  const double intrinsic_error =
      MaxAbsDiff(intrinsic, FixtureTensor(*io, "intrinsic"));
  EXPECT_LT(extrinsic_error, kExtrinsicTolerance);
  EXPECT_LT(intrinsic_error, kIntrinsicTolerance);
  RecordError("vggt.pose_enc_max_abs_error", pose_error);
  RecordError("vggt.depth_max_abs_error", depth_error);
  RecordError("vggt.world_points_max_abs_error", points_error);
  RecordError("vggt.extrinsic_max_abs_error", extrinsic_error);
  RecordError("vggt.intrinsic_max_abs_error", intrinsic_error);
}

TEST(VggtParityTest, ConversionOfTheStoredPoseEncodingMatches) {
  c10::InferenceMode guard;
  const auto io = OpenFixture("vggt_tiny.io.safetensors");
  const auto [extrinsic, intrinsic] =
      PoseEncodingToExtrinsicIntrinsic(FixtureTensor(*io, "pose_enc"), 56, 98);
  EXPECT_LT(MaxAbsDiff(extrinsic, FixtureTensor(*io, "extrinsic")), 1e-6);
  EXPECT_LT(MaxAbsDiff(intrinsic, FixtureTensor(*io, "intrinsic")), 1e-5);
}

class AttentionParityTest : public ::testing::TestWithParam<std::string> {};

TEST_P(AttentionParityTest, GlobalQkAndMatchScoreOfEveryBlock) {
  c10::InferenceMode guard;
  const auto io = OpenFixture("attn_tiny.io.safetensors");
  const std::string pair = GetParam();
  AggregatorRun run;
  for (int i = 0; i < 24; ++i) run.capture_global_blocks.insert(i);
  run.keep_layers = {23};
  const AggregatorOutput out = TinyModel().aggregator().Forward(
      FixtureTensor(*io, pair + ".images"), run);
  EXPECT_TRUE(
      at::equal(out.global_positions, FixtureTensor(*io, "global_pos")));
  EXPECT_LT(MaxAbsDiff(out.layers[23],
                       FixtureTensor(*io, pair + ".aggregated_tokens.23")),
            kTokenTolerance);
  double worst_qk = 0, worst_gamma = 0, worst_alpha = 0;
  for (int i = 0; i < 24; ++i) {
    const std::string prefix = pair + ".global." + std::to_string(i);
    const AttentionCapture& capture = out.global_captures.at(i);
    const double qk_error =
        std::max(MaxAbsDiff(capture.q, FixtureTensor(*io, prefix + ".q")),
                 MaxAbsDiff(capture.k, FixtureTensor(*io, prefix + ".k")));
    EXPECT_LT(qk_error, kQkTolerance) << prefix;
    worst_qk = std::max(worst_qk, qk_error);
    AttentionQk qk;
    qk.num_heads = 4;
    qk.tokens_per_frame = 33;
    qk.patch_start = out.patch_start_index;
    qk.head_dim = 16;
    const at::Tensor q = capture.q.contiguous(), k = capture.k.contiguous();
    qk.q.assign(q.data_ptr<float>(), q.data_ptr<float>() + q.numel());
    qk.k.assign(k.data_ptr<float>(), k.data_ptr<float>() + k.numel());
    MatchScoreOptions paper;
    paper.formula = MatchFormula::kPaper;  // the formula of attn_tiny.json
    const MatchScore score = ComputeMatchScore(qk, paper);
    const at::Tensor gamma = at::from_blob(
        const_cast<double*>(score.gamma.data()), {28}, at::kDouble);
    const double gamma_error =
        MaxAbsDiff(gamma, FixtureTensor(*io, prefix + ".gamma"));
    const double alpha_error = std::abs(
        score.alpha - FixtureTensor(*io, prefix + ".alpha").item<double>());
    EXPECT_LT(gamma_error, kGammaTolerance) << prefix;
    EXPECT_LT(alpha_error, kGammaTolerance) << prefix;
    worst_gamma = std::max(worst_gamma, gamma_error);
    worst_alpha = std::max(worst_alpha, alpha_error);
  }
  EXPECT_LT(MaxAbsDiff(out.global_captures.at(23).v,
                       FixtureTensor(*io, pair + ".global.23.v")),
            kQkTolerance);
  RecordError(pair + ".qk_max_abs_error", worst_qk);
  RecordError(pair + ".gamma_max_abs_error", worst_gamma);
  RecordError(pair + ".alpha_max_abs_error", worst_alpha);
}

INSTANTIATE_TEST_SUITE_P(Pairs,
                         AttentionParityTest,
                         ::testing::Values("identical", "unrelated"));

// Acceptance 2: the VGGT-1B tree from models/configs/vggt-1b.json, declared
// without allocating anything, has exactly the official parameters (names in
// state_dict order and shapes), track head excluded.
TEST(Vggt1bTreeTest, ParametersEqualOfficialKeyList) {
  const VggtModel model(LoadVggtConfig("models/configs/vggt-1b.json"));
  std::ifstream tsv(testing::FixturePath("vggt1b_keys.tsv"));
  ASSERT_TRUE(tsv) << "missing vggt1b_keys.tsv";
  struct Row {
    std::string name;
    std::vector<int64_t> shape;
  };
  std::vector<Row> expected;
  std::string line;
  bool header_seen = false;
  int64_t track_params = 0;
  while (std::getline(tsv, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> fields = Split(line, '\t');
    ASSERT_EQ(fields.size(), 6u) << line;
    if (!header_seen) {
      header_seen = true;  // the column names
      continue;
    }
    if (fields[5] != "yes") continue;  // non-persistent buffers
    if (StartsWith(fields[0], "track_head.")) {
      track_params += *ParseInt(fields[3]);
      continue;
    }
    Row row{fields[0], {}};
    for (const std::string& dim : Split(fields[1], 'x')) {
      row.shape.push_back(*ParseInt(dim));
    }
    expected.push_back(std::move(row));
  }
  ASSERT_EQ(expected.size(), 1403u);
  EXPECT_EQ(track_params, 65941396);
  const ParamList& params = model.params();
  ASSERT_EQ(params.size(), expected.size());
  std::map<std::string, int64_t> per_module;
  for (size_t i = 0; i < params.size(); ++i) {
    EXPECT_EQ(params[i].name, expected[i].name) << "entry " << i;
    EXPECT_EQ(params[i].shape, expected[i].shape) << params[i].name;
    // Declared, not allocated.
    EXPECT_FALSE(params[i].tensor->defined()) << params[i].name;
    int64_t numel = 1;
    for (int64_t d : params[i].shape) numel *= d;
    per_module[params[i].name.substr(0, params[i].name.find('.'))] += numel;
  }
  EXPECT_EQ(per_module["aggregator"], 909112320);
  EXPECT_EQ(per_module["camera_head"], 216174610);
  EXPECT_EQ(per_module["depth_head"], 32654562);
  EXPECT_EQ(per_module["point_head"], 32654628);
}

TEST(Vggt1bTreeTest, BuiltInDefaultsEqualTheShippedConfig) {
  EXPECT_EQ(VggtConfigToJson(VggtConfig{}),
            VggtConfigToJson(LoadVggtConfig("models/configs/vggt-1b.json")));
}

}  // namespace
}  // namespace vggt_slam::nn
