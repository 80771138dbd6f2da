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

// Loop-closure submaps are numbered from here, apart from regular submaps.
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

  // Verifies the candidates of the computed submap `record` (already in the
  // graph), whose frames are `live`. With lc_rerank_topk 1 every candidate
  // passing match_threshold is added, in retrieval order; otherwise the best
  // max_loops of them by alpha (ties: retrieval order). Appends every attempt
  // to record->loops and the accepted pairs to record->loop_submaps, and each
  // loop solve to summary->loop_solves.
  void Verify(const std::vector<LoopCandidate>& candidates,
              const std::vector<KeyframeImage>& live,
              SubmapRecord* record,
              SubmapSummary* summary);

  // Adds the accepted loops of a cached submap again, as they were.
  void Replay(const SubmapRecord& record, SubmapSummary* summary);

 private:
  struct ScoredCandidate {
    LoopAttempt attempt;  // outcome empty: passed the threshold
    LoopPairPrediction pair;
    KeyframeImage retrieved;
  };
  ScoredCandidate Score(const LoopCandidate& candidate,
                        const std::vector<KeyframeImage>& live,
                        SubmapRecord* record);
  void Accept(ScoredCandidate* scored,
              const std::vector<KeyframeImage>& live,
              SubmapRecord* record,
              SubmapSummary* summary);
  void AddToGraph(const SubmapPrediction& loop_submap,
                  const LoopAttempt& attempt,
                  const SubmapPrediction& query_submap,
                  SubmapSummary* summary);
  // The index the next accepted loop of `record` gets.
  int NextLoopIndex(const SubmapRecord& record) const;
  void CountAccepted(const SubmapRecord& record);

  const ReconstructOptions& options_;
  SubmapPredictor& predictor_;
  SubmapGraph& graph_;
  const KeyframeStore& keyframes_;
  std::filesystem::path cache_dir_;
  StageTimings* timings_;
  int num_accepted_ = 0;  // over the submaps finished so far
};

}  // namespace vggt_slam
