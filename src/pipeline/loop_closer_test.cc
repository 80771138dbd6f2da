#include "loop_closer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "vggt_slam/pipeline/sim_predictor.h"
#include "vggt_slam/testing/testing.h"

// The loop closer runs inside a reconstruction: these tests drive it through
// RunReconstruction on real 7-Scenes frames with the simulator, whose alpha
// is the true view overlap.
namespace vggt_slam {
namespace {
using testing::Contains;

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
    loop_pair_indices.push_back(submap_index);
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
  std::vector<int> loop_pair_indices;  // in call order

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
  // Candidate j of submap k is numbered from k and j alone (loop_closer.h),
  // whatever the graph made of the loops before it, so the stages of a
  // staged run can verify submaps apart.
  ASSERT_EQ(counting.loop_pair_indices.size(), result.loops.size());
  const int per_submap = options.retrieval.max_loops * options.lc_rerank_topk;
  std::map<int, int> ordinal;
  for (size_t i = 0; i < result.loops.size(); ++i) {
    const LoopAttempt& loop = result.loops[i];
    const int expected = kLoopSubmapBase + loop.query_submap * per_submap +
                         ordinal[loop.query_submap]++;
    EXPECT_EQ(counting.loop_pair_indices[i], expected) << i;
    EXPECT_EQ(loop.loop_submap_index, loop.accepted ? expected : -1) << i;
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
