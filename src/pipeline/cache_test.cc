#include "vggt_slam/pipeline/cache.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "vggt_slam/pipeline/reconstruct.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

FramePrediction RandomFrame(std::mt19937& rng,
                            int keyframe,
                            int width,
                            int height) {
  std::uniform_real_distribution<float> depth(0.2f, 8.0f);
  std::uniform_real_distribution<float> confidence(1.0f, 40.0f);
  FramePrediction frame;
  frame.keyframe_index = keyframe;
  frame.image_name = "frame-" + std::to_string(keyframe) + ".color.jpg";
  frame.timestamp_s = 1305031102.175304 + keyframe;
  frame.cam_from_world = Rigid3d::Identity();
  frame.cam_from_world.linear() =
      Eigen::AngleAxisd(0.1 * keyframe + 0.3,
                        Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  frame.cam_from_world.translation() =
      Eigen::Vector3d(0.1, -0.2, 0.3) * keyframe;
  frame.intrinsics << 400.5 + keyframe, 0.0, width / 2.0, 0.0, 401.25,
      height / 2.0, 0.0, 0.0, 1.0;
  frame.depth.resize(height, width);
  frame.confidence.resize(height, width);
  for (Eigen::Index i = 0; i < frame.depth.size(); ++i) {
    frame.depth.data()[i] = depth(rng);
    frame.confidence.data()[i] = confidence(rng);
  }
  frame.rgb.assign(static_cast<size_t>(width) * height * 3, 7);
  return frame;
}

void ExpectSameFrame(const FramePrediction& a, const FramePrediction& b) {
  EXPECT_EQ(a.keyframe_index, b.keyframe_index);
  EXPECT_EQ(a.image_name, b.image_name);
  EXPECT_EQ(a.timestamp_s, b.timestamp_s);
  EXPECT_TRUE(a.cam_from_world.matrix() == b.cam_from_world.matrix());
  EXPECT_TRUE(a.intrinsics == b.intrinsics);
  EXPECT_TRUE(a.depth == b.depth);
  EXPECT_TRUE(a.confidence == b.confidence);
}

TEST(Cache, ReductionRoundsToHalfFloats) {
  std::mt19937 rng(3);
  SubmapPrediction submap;
  submap.frames.push_back(RandomFrame(rng, 0, 20, 10));
  submap.frames[0].depth(0, 0) = 1.0f + 1.0f / 4096.0f;  // < half a step
  submap.frames[0].confidence(0, 1) = 1e6f;              // above half's range
  const SubmapPrediction original = submap;
  ReduceForCache(&submap);
  const FramePrediction& reduced = submap.frames[0];
  EXPECT_TRUE(reduced.rgb.empty());
  EXPECT_EQ(reduced.depth(0, 0), 1.0f);  // rounded down
  EXPECT_EQ(reduced.confidence(0, 1), kMaxHalfFloat);
  // Everything else within half a unit in the last place of an 11-bit
  // significand: relative error <= 2^-11.
  for (Eigen::Index i = 1; i < reduced.depth.size(); ++i) {
    const float before = original.frames[0].depth.data()[i];
    EXPECT_LE(std::abs(reduced.depth.data()[i] - before),
              std::ldexp(before, -11));
  }
  // Reducing again changes nothing: the cache stores these values exactly.
  SubmapPrediction again = submap;
  ReduceForCache(&again);
  EXPECT_TRUE(again.frames[0].depth == reduced.depth);
}

TEST(Cache, RecordRoundTripsExactly) {
  std::mt19937 rng(7);
  SubmapRecord record;
  record.prediction.submap_index = 4;
  for (int f = 0; f < 3; ++f) {
    record.prediction.frames.push_back(RandomFrame(rng, 10 + f, 24, 14));
    record.frame_info.push_back({100 + 5 * f, 640, 480});
  }
  ReduceForCache(&record.prediction);
  record.descriptors = DescriptorMatrix::Random(3, 6);
  record.semantic_embeddings = DescriptorMatrix::Random(2, 5);
  LoopAttempt rejected;
  rejected.query_submap = 4;
  rejected.query_frame = 1;
  rejected.query_keyframe = 11;
  rejected.query_image = "frame-11.color.jpg";
  rejected.retrieved_submap = 1;
  rejected.retrieved_frame = 2;
  rejected.retrieved_keyframe = 5;
  rejected.retrieved_image = "frame-5.color.jpg";
  rejected.distance = 0.3141592653589793;
  rejected.alpha = 0.5;
  rejected.outcome = "rejected: alpha below --match_threshold 0.850";
  LoopAttempt accepted = rejected;  // passed to the graph
  accepted.query_frame = 2;
  accepted.alpha = 0.9123456789012345;
  // A pair passed to the graph has no verdict yet.
  accepted.accepted = false;
  accepted.outcome = "";
  accepted.loop_submap_index = (1 << 24) + 3;
  LoopRecord loops;
  loops.submap_index = 4;
  loops.attempts = {rejected, accepted};
  SubmapPrediction loop;
  loop.submap_index = accepted.loop_submap_index;
  loop.is_loop_closure = true;
  loop.frames = {RandomFrame(rng, 12, 24, 14), RandomFrame(rng, 5, 24, 14)};
  ReduceForCache(&loop);
  loops.pairs = {loop};
  loops.fallbacks = {"loop pair: 3 pixels with non-finite depth set to 0"};
  loops.verification_s = 0.5;
  record.fallbacks = {"12 pixels with non-finite depth or confidence set to 0"};
  record.network_s = 1.25;
  record.semantic_s = 0.125;

  const fs::path dir = testing::MakeTempDir("cache_round_trip");
  const fs::path path = SubmapCachePath(dir, 4);
  EXPECT_EQ(path.filename(), "submap_000004.safetensors");
  WriteSubmapRecord(path, record);
  // Two half-float maps per frame dominate the file.
  const size_t pixels = 3 * 24 * 14;
  EXPECT_GT(fs::file_size(path), pixels * 4);
  EXPECT_LT(fs::file_size(path), pixels * 4 + 8192);

  const SubmapRecord read = ReadSubmapRecord(path);
  EXPECT_EQ(read.prediction.submap_index, 4);
  ASSERT_EQ(read.prediction.frames.size(), 3u);
  for (int f = 0; f < 3; ++f) {
    ExpectSameFrame(read.prediction.frames[f], record.prediction.frames[f]);
    EXPECT_EQ(read.frame_info[f].input_index, 100 + 5 * f);
    EXPECT_EQ(read.frame_info[f].original_width, 640);
  }
  EXPECT_TRUE(read.descriptors == record.descriptors);
  EXPECT_TRUE(read.semantic_embeddings == record.semantic_embeddings);
  EXPECT_EQ(read.semantic_s, 0.125);
  EXPECT_EQ(read.fallbacks, record.fallbacks);
  EXPECT_EQ(read.network_s, 1.25);
  EXPECT_TRUE(ReadCachedDescriptors(path) == record.descriptors);

  ExpectSameFrame(ReadCachedFrame(path, 2), record.prediction.frames[2]);
  EXPECT_THROW(ReadCachedFrame(path, 3), InputError);

  const fs::path loops_path = LoopCachePath(dir, 4);
  EXPECT_EQ(loops_path.filename(), "loops_000004.safetensors");
  WriteLoopRecord(loops_path, loops);
  const LoopRecord read_loops = ReadLoopRecord(loops_path);
  EXPECT_EQ(read_loops.submap_index, 4);
  ASSERT_EQ(read_loops.attempts.size(), 2u);
  EXPECT_EQ(read_loops.attempts[1].alpha, accepted.alpha);
  EXPECT_EQ(read_loops.attempts[0].distance, rejected.distance);
  EXPECT_FALSE(read_loops.attempts[1].accepted);
  EXPECT_EQ(read_loops.attempts[0].outcome, rejected.outcome);
  EXPECT_EQ(read_loops.attempts[1].outcome, "");
  EXPECT_EQ(read_loops.attempts[1].loop_submap_index,
            accepted.loop_submap_index);
  EXPECT_EQ(read_loops.attempts[0].retrieved_image, "frame-5.color.jpg");
  ASSERT_EQ(read_loops.pairs.size(), 1u);
  EXPECT_TRUE(read_loops.pairs[0].is_loop_closure);
  EXPECT_EQ(read_loops.pairs[0].submap_index, loop.submap_index);
  ExpectSameFrame(read_loops.pairs[0].frames[1], loop.frames[1]);
  EXPECT_EQ(read_loops.fallbacks, loops.fallbacks);
  EXPECT_EQ(read_loops.verification_s, 0.5);
  // The submap file is not a loop file, nor the other way round.
  EXPECT_THROW(ReadLoopRecord(path), InputError);
  EXPECT_THROW(ReadSubmapRecord(loops_path), InputError);
}

TEST(Cache, LoopRecordWithoutItsPairsIsCorrupt) {
  LoopRecord loops;
  loops.submap_index = 2;
  LoopAttempt passed;
  passed.query_submap = 2;
  loops.attempts = {passed};  // passed to the graph, but no pair stored
  const fs::path path =
      LoopCachePath(testing::MakeTempDir("cache_loops_corrupt"), 2);
  WriteLoopRecord(path, loops);
  EXPECT_TRUE(
      testing::Contains(testing::InputErrorOf([&] { ReadLoopRecord(path); }),
                        "loop pairs do not match the attempts"));
}

TEST(Cache, CorruptFilesAreErrorsNamingTheFile) {
  std::mt19937 rng(1);
  SubmapRecord record;
  record.prediction.submap_index = 0;
  record.prediction.frames.push_back(RandomFrame(rng, 0, 8, 6));
  record.frame_info.push_back({0, 8, 6});
  ReduceForCache(&record.prediction);
  const fs::path dir = testing::MakeTempDir("cache_corrupt");
  const fs::path path = SubmapCachePath(dir, 0);
  WriteSubmapRecord(path, record);
  fs::resize_file(path, fs::file_size(path) - 10);
  try {
    ReadSubmapRecord(path);
    FAIL() << "a truncated cache file must be an error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find(path.string()), std::string::npos)
        << error.what();
  }
  EXPECT_THROW(ReadSubmapRecord(dir / "missing.safetensors"), InputError);
}

ReconstructOptions FingerprintOptions() {
  ReconstructOptions options;
  options.image_path = "/data/in";
  options.output_path = "/data/out";
  return options;
}

std::string ResumeError(const fs::path& cache_dir, const nlohmann::json& now) {
  try {
    CheckRunManifest(cache_dir, now, "/data/out");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(RunManifest, SameRunResumesAndTheFirstDifferenceIsNamed) {
  const fs::path cache = testing::MakeTempDir("run_manifest");
  const std::vector<std::string> names = {"a.png", "b.png"};
  const std::vector<ModelFile> models = {{"vggt_weights", "/w", 1, "ab"}};
  const nlohmann::json fingerprint =
      RunFingerprint(FingerprintOptions(), names, models, "sim", "truth", "");
  EXPECT_FALSE(HasRunManifest(cache));
  WriteRunManifest(cache, fingerprint);
  EXPECT_TRUE(HasRunManifest(cache));
  EXPECT_EQ(ResumeError(cache, fingerprint), "");

  // Folders, exports, resume and threads may change between the two runs.
  ReconstructOptions moved = FingerprintOptions();
  moved.image_path = "/elsewhere";
  moved.output_path = "/other";
  moved.exports.voxel_size = 0.5;
  moved.resume = true;
  moved.vggt.num_threads = 7;
  EXPECT_EQ(
      ResumeError(cache,
                  RunFingerprint(moved, names, models, "sim", "truth", "")),
      "");

  ReconstructOptions sigma = FingerprintOptions();
  sigma.backend.sigma = 0.1;
  EXPECT_EQ(
      ResumeError(cache,
                  RunFingerprint(sigma, names, models, "sim", "truth", "")),
      "cannot resume the run in /data/out: options.backend.sigma (cached "
      "run: 0.05, now: 0.1) differs; use the same options, or start "
      "over with --overwrite 1");
  const std::string renamed = ResumeError(cache,
                                          RunFingerprint(FingerprintOptions(),
                                                         {"a.png", "c.png"},
                                                         models,
                                                         "sim",
                                                         "truth",
                                                         ""));
  EXPECT_NE(renamed.find("images.names_fnv1a"), std::string::npos) << renamed;
  const std::string other_model =
      ResumeError(cache,
                  RunFingerprint(FingerprintOptions(),
                                 names,
                                 {{"vggt_weights", "/w", 1, "cd"}},
                                 "sim",
                                 "truth",
                                 ""));
  EXPECT_NE(other_model.find("model_sha256.vggt_weights (cached run: \"ab\""),
            std::string::npos)
      << other_model;
  // Keyframe embeddings of another model (or none) are not resumed.
  const std::string other_semantic = ResumeError(
      cache,
      RunFingerprint(
          FingerprintOptions(), names, models, "sim", "truth", "pe@1234"));
  EXPECT_NE(
      other_semantic.find("semantic (cached run: \"\", now: \"pe@1234\")"),
      std::string::npos)
      << other_semantic;
}

TEST(RunManifest, UnreadableOrOlderManifestsAreRefused) {
  const fs::path cache = testing::MakeTempDir("run_manifest_bad");
  const nlohmann::json fingerprint =
      RunFingerprint(FingerprintOptions(), {"a.png"}, {}, "sim", "", "");
  WriteFileAtomically(cache / "run.json",
                      [](std::ostream& out) { out << "{broken"; });
  EXPECT_NE(ResumeError(cache, fingerprint).find("is unreadable"),
            std::string::npos);
  WriteFileAtomically(cache / "run.json", [](std::ostream& out) {
    out << R"({"format": "vggt-slam-run/1", "fingerprint": {}})";
  });
  EXPECT_NE(ResumeError(cache, fingerprint)
                .find("written by another version of vggt-slam (format "
                      "vggt-slam-run/1"),
            std::string::npos);
}

TEST(RunManifest, CountsConsecutiveSubmapsWithBothFiles) {
  const fs::path cache = testing::MakeTempDir("count_submaps");
  EXPECT_EQ(CountCachedSubmaps(cache), 0);
  const auto touch = [](const fs::path& path) {
    WriteFileAtomically(path, [](std::ostream& out) { out << "x"; });
  };
  for (int k : {0, 1, 2, 4}) touch(SubmapCachePath(cache, k));
  for (int k : {0, 1, 3, 4}) touch(LoopCachePath(cache, k));
  // Submap 2 has no loop file (its verification did not finish).
  EXPECT_EQ(CountCachedSubmaps(cache), 2);
}

}  // namespace
}  // namespace vggt_slam
