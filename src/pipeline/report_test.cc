#include "vggt_slam/pipeline/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "vggt_slam/pipeline/options_json.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
using nlohmann::json;

// Options that differ from every default, so that a field written from the
// wrong source (or a default) shows.
ReconstructOptions SimOptions() {
  ReconstructOptions options;
  options.image_path = "/data/kitchen/images";
  options.output_path = "/tmp/out";
  options.input.image_stride = 3;
  options.input.max_image_count = 120;
  options.keyframes.min_disparity_px = 42.5;
  options.submap_size = 7;
  options.backend.conf_threshold_percent = 33.0;
  options.backend.alignment.method = AlignmentMethod::kSim3;
  options.retrieval.max_loops = 2;
  options.retrieval.lc_threshold = 0.8;
  options.match_threshold = 0.61;
  options.match_layer = 9;
  options.match_formula = MatchFormula::kPaper;
  options.lc_rerank_topk = 3;
  options.salad_input = SaladInput::kOriginal;
  options.export_loop_plots = true;
  options.camera_model = CameraModel::kKnown;
  options.intrinsics = {585.0, 586.0, 320.5, 240.25};
  options.exports.output_type = ColmapFormat::kText;
  options.exports.export_mvs = true;
  options.exports.voxel_size = 0.02;
  options.exports.overwrite = true;
  options.resume = true;
  options.predictor = PredictorKind::kSim;
  options.sim.dataset_path = "/data/kitchen";
  options.sim.noise = SimNoiseOptions::Vggt();
  options.sim.seed = 17;
  return options;
}

LoopAttempt Loop(int query_submap, double alpha, bool accepted) {
  LoopAttempt loop;
  loop.query_submap = query_submap;
  loop.query_frame = 3;
  loop.query_keyframe = 10 * query_submap + 3;
  loop.query_image = "q" + std::to_string(query_submap) + ".png";
  loop.retrieved_submap = 0;
  loop.retrieved_frame = 1;
  loop.retrieved_keyframe = 1;
  loop.retrieved_image = "r.png";
  loop.distance = 0.125 * query_submap;
  loop.alpha = alpha;
  loop.accepted = accepted;
  loop.outcome = accepted ? "accepted" : "alpha below the threshold";
  return loop;
}

ReconstructResult HandResult() {
  ReconstructResult result;
  result.predictor = "simulator (test)";
  result.retrieval = "ground truth";
  result.num_listed = 400;
  result.num_images = 134;
  result.num_non_images = 2;
  result.unreadable = {"a.jpg: truncated", "b.png: not an image"};
  result.num_frames_read = 132;
  result.num_keyframes = 20;
  result.num_submaps = 3;
  result.num_resumed_submaps = 1;
  result.loops = {Loop(2, 0.91, true), Loop(2, 0.4, false), Loop(3, 0.7, true)};
  result.num_loops_accepted = 2;
  result.num_nodes = 5;
  result.num_edges = 6;
  result.final_cost = 12.5;
  for (int k = 0; k < 3; ++k) {
    SubmapSummary submap;
    submap.submap_index = k;
    submap.first_keyframe = 7 * k;
    submap.last_keyframe = 7 * k + 7;
    submap.num_frames = 8;
    submap.from_cache = k == 0;
    submap.scale = 1.5 + k;  // never reported for submap 0
    submap.scale_pixels = "confident";
    submap.scale_num_pixels = 1000 * k;
    submap.confidence_threshold = 2.25f;
    submap.solve.solved = true;
    submap.solve.iterations = 4 + k;
    submap.solve.final_cost = 0.5 * k;
    if (k == 2) submap.loop_solves.resize(2);
    submap.fallbacks = {"fallback " + std::to_string(k)};
    submap.predictor_s = 0.25 * k;
    submap.cache_bytes = 1000u + k;
    result.submaps.push_back(submap);
  }
  result.exports.sparse_path = "/tmp/out/sparse/0";
  result.exports.num_images = 20;
  result.exports.num_points3D = 5000;
  StageTimings& t = result.timings;
  t.image_reading_s = 1.0;
  t.keyframe_selection_s = 2.0;
  t.input_wait_s = 0.25;
  t.first_input_wait_s = 0.125;
  t.preprocessing_s = 0.5;
  t.network_s = 30.0;
  t.retrieval_s = 0.25;
  t.verification_s = 3.0;
  t.optimisation_s = 1.5;
  t.semantic_s = 2.0;
  t.cache_s = 0.75;
  t.export_s = 4.0;
  t.total_s = 46.0;  // the stages above plus 1 s of untimed work
  result.peak_rss_bytes = size_t{3} << 30;
  result.peak_cuda_bytes = size_t{5} << 30;
  result.cache_bytes = 123456789;
  return result;
}

// Acceptance (issue 15): report.json holds every option, nested as the
// structs are, and reads back to the same options.
TEST(Report, HoldsEveryOptionActuallyUsed) {
  const ReconstructOptions options = SimOptions();
  const json report = json::parse(ReconstructReportJson(options, HandResult()));
  EXPECT_EQ(report.at("format"), "vggt-slam-reconstruct-report/2");
  const json& o = report.at("options");
  EXPECT_EQ(o, ToJson(options));
  EXPECT_EQ(o.at("image_path"), "/data/kitchen/images");
  EXPECT_EQ(o.at("input").at("image_stride"), 3);
  EXPECT_EQ(o.at("keyframes").at("min_disparity_px"), 42.5);
  EXPECT_EQ(o.at("backend").at("conf_threshold_percent"), 33.0);
  EXPECT_EQ(o.at("backend").at("alignment").at("method"), "sim3");
  EXPECT_EQ(o.at("backend").at("solver").at("max_iterations"), 100);
  EXPECT_EQ(o.at("match_formula"), "paper");
  EXPECT_EQ(o.at("intrinsics"), json({585.0, 586.0, 320.5, 240.25}));
  EXPECT_EQ(o.at("exports").at("output_type"), "TXT");
  EXPECT_EQ(o.at("sim").at("noise").at("preset"), "vggt");
  EXPECT_EQ(o.at("sim").at("seed"), 17);
  EXPECT_EQ(o.at("vggt").at("precision"), "auto");
  EXPECT_EQ(ToJson(ReconstructOptionsFromJson(o, "report")), o);
}

TEST(Report, ResolvedSettingsAndModelFiles) {
  ReconstructResult result = HandResult();
  result.provenance.model_files = {
      {"vggt_weights", "/w/vggt.safetensors", 5000000000ull, "ab12"},
      {"salad_weights", "/w/salad.ckpt", 350000000ull, "cd34"}};
  result.provenance.resolved = {{"vggt.device", "cpu"},
                                {"vggt.precision", "fp32"}};
  const json report = json::parse(ReconstructReportJson(SimOptions(), result));
  const json& files = report.at("model_files");
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[0].at("role"), "vggt_weights");
  EXPECT_EQ(files[0].at("path"), "/w/vggt.safetensors");
  EXPECT_EQ(files[0].at("bytes"), 5000000000ull);
  EXPECT_EQ(files[0].at("sha256"), "ab12");
  EXPECT_EQ(files[1].at("role"), "salad_weights");
  EXPECT_EQ(report.at("resolved"),
            json({{"vggt.device", "cpu"}, {"vggt.precision", "fp32"}}));
}

TEST(Report, RecordedRunReadsBackOptionsAndModels) {
  const std::filesystem::path path =
      testing::MakeTempDir("recorded_run") / "report.json";
  ReconstructResult result = HandResult();
  result.provenance.model_files = {
      {"vggt_weights", "/w/vggt.safetensors", 12, "ab12"}};
  WriteReconstructReport(path, SimOptions(), result);
  const RecordedRun run = ReadRecordedRun(path);
  EXPECT_EQ(ToJson(run.options), ToJson(SimOptions()));
  EXPECT_EQ(run.models.source, path.string());
  ASSERT_EQ(run.models.files.size(), 1u);
  EXPECT_EQ(run.models.files[0].role, "vggt_weights");
  EXPECT_EQ(run.models.files[0].path, "/w/vggt.safetensors");
  EXPECT_EQ(run.models.files[0].bytes, 12u);
  EXPECT_EQ(run.models.files[0].sha256, "ab12");
}

TEST(Report, RecordedRunRefusesOtherFiles) {
  const std::filesystem::path dir = testing::MakeTempDir("recorded_bad");
  const auto error_of = [&](const std::string& name, const std::string& text) {
    WriteFileAtomically(dir / name, [&](std::ostream& out) { out << text; });
    try {
      ReadRecordedRun(dir / name);
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of("a.json", "{not json").find("is not JSON"),
            std::string::npos);
  EXPECT_NE(error_of("b.json", R"({"format": "vggt-slam-simulate/1"})")
                .find("has format vggt-slam-simulate/1"),
            std::string::npos);
  const std::string unknown = error_of(
      "c.json",
      R"({"format": "vggt-slam-reconstruct-report/2", "options": {"x": 1}})");
  EXPECT_NE(unknown.find("c.json: unknown option 'x'"), std::string::npos)
      << unknown;
  EXPECT_THROW(ReadRecordedRun(dir / "missing.json"), InputError);
}

TEST(Report, SubmapLogLineSaysWhatHappened) {
  SubmapSummary summary;
  summary.submap_index = 2;
  summary.first_keyframe = 16;
  summary.last_keyframe = 32;
  summary.num_frames = 17;
  summary.scale = 1.23456;
  summary.scale_pixels = "overlap";
  summary.scale_num_pixels = 900;
  summary.confidence_threshold = 2.5f;
  summary.solve.solved = true;
  summary.solve.iterations = 4;
  summary.solve.initial_cost = 0.5;
  summary.solve.final_cost = 1.25e-5;
  SolveSummary loop_solve;
  loop_solve.iterations = 7;
  loop_solve.initial_cost = 3.0;
  loop_solve.final_cost = 0.01;
  summary.loop_solves = {loop_solve};
  LoopAttempt accepted;
  accepted.query_keyframe = 30;
  accepted.retrieved_keyframe = 2;
  accepted.retrieved_submap = 0;
  accepted.distance = 0.4;
  accepted.alpha = 0.9;
  accepted.accepted = true;
  accepted.outcome = "accepted";
  EXPECT_EQ(SubmapLogLine(summary, {accepted}, true),
            "submap 2: keyframes 16-32 (17 frames), scale 1.2346 [overlap, "
            "900 px], conf > 2.500, LM 4 it, cost 5.00e-01 -> 1.25e-05; loop "
            "kf 30 -> kf 2 (submap 0, d 0.400) alpha 0.900: accepted (LM 7 it, "
            "cost 3.00e+00 -> 1.00e-02)");
  summary.submap_index = 0;
  summary.from_cache = true;
  summary.solve.solved = false;
  EXPECT_EQ(SubmapLogLine(summary, {}, false),
            "submap 0 (cached): keyframes 16-32 (17 frames), scale - (first), "
            "conf > 2.500, LM skipped, no retrieval");
  EXPECT_NE(SubmapLogLine(summary, {}, true).find(", no loop candidate"),
            std::string::npos);
}

TEST(Report, CountsAndMemory) {
  const ReconstructResult result = HandResult();
  const json report = json::parse(ReconstructReportJson(SimOptions(), result));
  const json& c = report.at("counts");
  EXPECT_EQ(c.at("images_listed"), 400);
  EXPECT_EQ(c.at("images"), 134);
  EXPECT_EQ(c.at("non_image_files"), 2);
  EXPECT_EQ(c.at("unreadable_images"), 2);
  EXPECT_EQ(c.at("frames_read"), 132);
  EXPECT_EQ(c.at("keyframes"), 20);
  EXPECT_EQ(c.at("submaps"), 3);
  EXPECT_EQ(c.at("resumed_submaps"), 1);
  EXPECT_EQ(c.at("loop_candidates"), 3);
  EXPECT_EQ(c.at("loops_accepted"), 2);
  EXPECT_EQ(c.at("nodes"), 5);
  EXPECT_EQ(c.at("edges"), 6);
  EXPECT_EQ(report.at("unreadable"), json(result.unreadable));
  EXPECT_EQ(report.at("final_cost"), 12.5);
  EXPECT_EQ(report.at("predictor"), "simulator (test)");
  EXPECT_EQ(report.at("retrieval"), "ground truth");
  EXPECT_EQ(report.at("memory").at("peak_rss_bytes"), size_t{3} << 30);
  EXPECT_EQ(report.at("memory").at("peak_cuda_bytes"), size_t{5} << 30);
  EXPECT_EQ(report.at("memory").at("cache_bytes"), 123456789);
  EXPECT_EQ(report.at("outputs").at("sparse"), "/tmp/out/sparse/0");
  EXPECT_EQ(report.at("outputs").at("images"), 20);
  EXPECT_EQ(report.at("outputs").at("points3D"), 5000);
}

TEST(Report, InputNamesTheFolderOrTheVideoAndWhereItEnded) {
  ReconstructResult result = HandResult();
  ReconstructOptions options = SimOptions();
  options.image_path = "/data/images";
  EXPECT_EQ(json::parse(ReconstructReportJson(options, result)).at("input"),
            json({{"kind", "images"}, {"path", "/data/images"}}));
  options.image_path.clear();
  options.video_path = "/data/walk.mp4";
  VideoSummary& video = result.video;
  video.path = options.video_path;
  video.fps = 30.0;
  video.announced_frames = 300;
  video.frames_decoded = 212;
  video.ended_early = true;
  video.last_good_frame = 211;
  video.last_good_timestamp_s = 7.033;
  video.warning = "/data/walk.mp4 ends early: frame 212 ...";
  const json input =
      json::parse(ReconstructReportJson(options, result)).at("input");
  EXPECT_EQ(input.at("kind"), "video");
  EXPECT_EQ(input.at("path"), "/data/walk.mp4");
  EXPECT_EQ(input.at("fps"), 30.0);
  EXPECT_EQ(input.at("announced_frames"), 300);
  EXPECT_EQ(input.at("frames_decoded"), 212);
  EXPECT_EQ(input.at("ended_early"), true);
  EXPECT_EQ(input.at("last_good_frame"), 211);
  EXPECT_EQ(input.at("last_good_timestamp_s"), 7.033);
  EXPECT_EQ(input.at("warning"), video.warning);
}

TEST(Report, TimingsPerKeyframeAreTotalsOverKeyframes) {
  const ReconstructResult result = HandResult();
  const json timings =
      json::parse(ReconstructReportJson(SimOptions(), result)).at("timings");
  const json& total = timings.at("total_s");
  const json& per_keyframe = timings.at("per_keyframe_s");
  const char* stages[] = {"image_reading",
                          "keyframe_selection",
                          "preprocessing",
                          "network",
                          "retrieval",
                          "verification",
                          "optimisation",
                          "semantic",
                          "cache",
                          "export"};
  double stage_sum = 0.0;
  double stage_sum_per_keyframe = 0.0;
  for (const char* stage : stages) {
    stage_sum += total.at(stage).get<double>();
    stage_sum_per_keyframe += per_keyframe.at(stage).get<double>();
    EXPECT_DOUBLE_EQ(per_keyframe.at(stage).get<double>(),
                     total.at(stage).get<double>() / 20.0)
        << stage;
  }
  // The ten stages are the hand-set 45 s; the total keeps its own value
  // (untimed work), and is not below the stages' sum.
  EXPECT_DOUBLE_EQ(stage_sum, 45.0);
  EXPECT_DOUBLE_EQ(stage_sum_per_keyframe, 45.0 / 20.0);
  EXPECT_EQ(total.at("total"), 46.0);
  EXPECT_DOUBLE_EQ(per_keyframe.at("total").get<double>(), 46.0 / 20.0);
  EXPECT_EQ(total.at("network"), 30.0);
  EXPECT_EQ(total.at("semantic"), 2.0);
  // The ten stages, the network side's wait for the reading side (which
  // overlaps the reading stages), the part of it before the first submap
  // and the total.
  EXPECT_EQ(total.at("input_wait"), 0.25);
  EXPECT_EQ(total.at("input_wait_first"), 0.125);
  EXPECT_EQ(total.size(), 13u);
  EXPECT_EQ(per_keyframe.size(), 13u);
}

// The keyframe embeddings' section: null when off, else the model and count.
TEST(Report, SemanticSectionWhenEmbeddingsAreOn) {
  ReconstructResult result = HandResult();
  EXPECT_TRUE(json::parse(ReconstructReportJson(SimOptions(), result))
                  .at("semantic")
                  .is_null());
  result.semantic.model = "PE-Core pe-core-tiny-test, cpu, fp32";
  result.semantic.model_id = "pe-core-tiny-test@0123456789abcdef";
  result.semantic.num_embeddings = 20;
  result.semantic.path = "/tmp/out/semantic/keyframe_embeddings.safetensors";
  const json semantic =
      json::parse(ReconstructReportJson(SimOptions(), result)).at("semantic");
  EXPECT_EQ(semantic.at("model_id"), "pe-core-tiny-test@0123456789abcdef");
  EXPECT_EQ(semantic.at("embeddings"), 20);
  EXPECT_EQ(semantic.at("path"),
            "/tmp/out/semantic/keyframe_embeddings.safetensors");
}

TEST(Report, NoKeyframesGivesZeroNotNan) {
  ReconstructResult result = HandResult();
  result.num_keyframes = 0;
  const json per_keyframe =
      json::parse(ReconstructReportJson(SimOptions(), result))
          .at("timings")
          .at("per_keyframe_s");
  for (const auto& [stage, value] : per_keyframe.items()) {
    EXPECT_EQ(value.get<double>(), 0.0) << stage;
  }
}

TEST(Report, EveryLoopAttemptWithItsAlphaInOrder) {
  const ReconstructResult result = HandResult();
  const json loops =
      json::parse(ReconstructReportJson(SimOptions(), result)).at("loops");
  ASSERT_EQ(loops.size(), 3u);
  const double alphas[] = {0.91, 0.4, 0.7};
  const bool accepted[] = {true, false, true};
  const int query_submaps[] = {2, 2, 3};
  for (size_t i = 0; i < 3; ++i) {
    const json& loop = loops[i];
    EXPECT_EQ(loop.at("alpha"), alphas[i]);
    EXPECT_EQ(loop.at("accepted"), accepted[i]);
    EXPECT_EQ(loop.at("outcome"),
              accepted[i] ? "accepted" : "alpha below the threshold");
    EXPECT_EQ(loop.at("query_submap"), query_submaps[i]);
    EXPECT_EQ(loop.at("query_frame"), 3);
    EXPECT_EQ(loop.at("query_keyframe"), 10 * query_submaps[i] + 3);
    EXPECT_EQ(loop.at("query_image"),
              "q" + std::to_string(query_submaps[i]) + ".png");
    EXPECT_EQ(loop.at("retrieved_submap"), 0);
    EXPECT_EQ(loop.at("retrieved_frame"), 1);
    EXPECT_EQ(loop.at("retrieved_keyframe"), 1);
    EXPECT_EQ(loop.at("retrieved_image"), "r.png");
    EXPECT_EQ(loop.at("distance"), 0.125 * query_submaps[i]);
  }
}

TEST(Report, SubmapsWithScaleOnlyAfterTheFirst) {
  const json submaps =
      json::parse(ReconstructReportJson(SimOptions(), HandResult()))
          .at("submaps");
  ASSERT_EQ(submaps.size(), 3u);
  EXPECT_TRUE(submaps[0].at("scale").is_null());
  EXPECT_EQ(submaps[1].at("scale"), 2.5);
  EXPECT_EQ(submaps[2].at("scale"), 3.5);
  for (int k = 0; k < 3; ++k) {
    const json& submap = submaps[k];
    EXPECT_EQ(submap.at("submap_index"), k);
    EXPECT_EQ(submap.at("first_keyframe"), 7 * k);
    EXPECT_EQ(submap.at("last_keyframe"), 7 * k + 7);
    EXPECT_EQ(submap.at("from_cache"), k == 0);
    EXPECT_EQ(submap.at("scale_num_pixels"), 1000 * k);
    EXPECT_EQ(submap.at("confidence_threshold"), 2.25);
    EXPECT_EQ(submap.at("solve").at("iterations"), 4 + k);
    EXPECT_EQ(submap.at("solve").at("final_cost"), 0.5 * k);
    EXPECT_EQ(submap.at("loop_solves").size(), k == 2 ? 2u : 0u);
    EXPECT_EQ(submap.at("fallbacks"), json({"fallback " + std::to_string(k)}));
    EXPECT_EQ(submap.at("predictor_s"), 0.25 * k);
    EXPECT_EQ(submap.at("cache_bytes"), 1000 + k);
  }
}

TEST(Report, WrittenFileIsTheJson) {
  const std::filesystem::path dir = testing::MakeTempDir("report_test");
  const std::filesystem::path path = dir / "report.json";
  const ReconstructOptions options = SimOptions();
  const ReconstructResult result = HandResult();
  WriteReconstructReport(path, options, result);
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), ReconstructReportJson(options, result));
  // Written under a temporary name and renamed: nothing else is left.
  int entries = 0;
  for ([[maybe_unused]] const auto& entry :
       std::filesystem::directory_iterator(dir)) {
    ++entries;
  }
  EXPECT_EQ(entries, 1);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace vggt_slam
