// Loop closure of a reconstruct run (METHOD.md §5): the retrieval candidates
// of a new submap are verified, each in the one predictor pass that also
// gives its 2-frame loop submap, and the accepted ones go into the graph.
#pragma once

#include <filesystem>
#include <vector>

#include "keyframe_store.h"
#include "vggt_slam/backend/submap_graph.h"
#include "vggt_slam/frontend/retrieval.h"
#include "vggt_slam/frontend/submap_predictor.h"
#include "vggt_slam/pipeline/cache.h"
#include "vggt_slam/pipeline/reconstruct.h"

namespace vggt_slam {

// Loop-closure submaps are numbered from here, apart from regular submaps:
// candidate j of regular submap k is kLoopSubmapBase + k * C + j, C the
// candidates per submap, so that a pair's number (which seeds the
// simulator) never depends on the graph's verdicts on earlier loops, and a
// staged run can verify submaps in any order.
constexpr int kLoopSubmapBase = 1 << 24;

class LoopCloser {
 public:
  // Every reference must outlive the closer; `timings` receives the image
  // reading, verification, cache and optimisation seconds it spends.
  LoopCloser(const ReconstructOptions& options,
             SubmapPredictor& predictor,
             SubmapGraph& graph,
             const KeyframeStore& keyframes,
             std::filesystem::path cache_dir,
             StageTimings* timings);

  // Verifies the candidates of regular submap `submap_index`, whose frames
  // (with pixels) are `frames`, without the graph: each candidate is scored
  // in the one predictor pass that also gives its 2-frame loop submap. With
  // lc_rerank_topk 1 every candidate passing match_threshold goes on;
  // otherwise the best max_loops of them by alpha (ties: retrieval order).
  // The pairs that go on have an empty outcome, in retrieval order.
  LoopRecord Verify(int submap_index,
                    const std::vector<LoopCandidate>& candidates,
                    const std::vector<KeyframeImage>& frames);

  // Adds the pairs that verification passed to the graph, after their
  // regular submap `query_submap` (already in it), in order; returns every
  // attempt with its outcome ("accepted" or the back end's refusal) and
  // appends each loop solve to summary->loop_solves.
  std::vector<LoopAttempt> Apply(const SubmapPrediction& query_submap,
                                 const LoopRecord& loops,
                                 SubmapSummary* summary);

 private:
  struct ScoredCandidate {
    LoopAttempt attempt;  // outcome empty: passed the threshold
    LoopPairPrediction pair;
    KeyframeImage retrieved;
  };
  ScoredCandidate Score(int submap_index,
                        int candidate_index,
                        const LoopCandidate& candidate,
                        const std::vector<KeyframeImage>& frames,
                        LoopRecord* record);
  // Finalises the pair's prediction and moves it into `record`.
  void Pass(ScoredCandidate* scored,
            const std::vector<KeyframeImage>& frames,
            LoopRecord* record);
  void AddToGraph(const SubmapPrediction& loop_submap,
                  const LoopAttempt& attempt,
                  const SubmapPrediction& query_submap,
                  SubmapSummary* summary);

  const ReconstructOptions& options_;
  SubmapPredictor& predictor_;
  SubmapGraph& graph_;
  const KeyframeStore& keyframes_;
  std::filesystem::path cache_dir_;
  StageTimings* timings_;
};

}  // namespace vggt_slam
