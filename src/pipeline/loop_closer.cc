#include "loop_closer.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/string.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {

LoopCloser::LoopCloser(const ReconstructOptions& options,
                       SubmapPredictor& predictor,
                       SubmapGraph& graph,
                       const KeyframeStore& keyframes,
                       std::filesystem::path cache_dir,
                       StageTimings* timings)
    : options_(options),
      predictor_(predictor),
      graph_(graph),
      keyframes_(keyframes),
      cache_dir_(std::move(cache_dir)),
      timings_(timings) {}

LoopRecord LoopCloser::Verify(int submap_index,
                              const std::vector<LoopCandidate>& candidates,
                              const std::vector<KeyframeImage>& frames) {
  LoopRecord record;
  record.submap_index = submap_index;
  std::vector<ScoredCandidate> scored;
  for (size_t j = 0; j < candidates.size(); ++j) {
    scored.push_back(Score(
        submap_index, static_cast<int>(j), candidates[j], frames, &record));
  }
  std::vector<bool> chosen(scored.size(), false);
  if (options_.lc_rerank_topk == 1) {
    // Each candidate on its own, in retrieval order.
    for (size_t i = 0; i < scored.size(); ++i) {
      chosen[i] = scored[i].attempt.outcome.empty();
    }
  } else {
    // Re-ranking (paper §IV-C): the best max_loops by alpha among those
    // passing the threshold (ties: retrieval order), in retrieval order.
    std::vector<size_t> passing;
    for (size_t i = 0; i < scored.size(); ++i) {
      if (scored[i].attempt.outcome.empty()) passing.push_back(i);
    }
    std::stable_sort(passing.begin(), passing.end(), [&](size_t a, size_t b) {
      return scored[a].attempt.alpha > scored[b].attempt.alpha;
    });
    const size_t keep = std::min(
        passing.size(), static_cast<size_t>(options_.retrieval.max_loops));
    for (size_t r = 0; r < keep; ++r) chosen[passing[r]] = true;
  }
  for (size_t i = 0; i < scored.size(); ++i) {
    if (chosen[i]) {
      Pass(&scored[i], frames, &record);
    } else if (scored[i].attempt.outcome.empty()) {
      scored[i].attempt.outcome = "rejected: re-ranked below the best " +
                                  std::to_string(options_.retrieval.max_loops) +
                                  " of " + std::to_string(scored.size()) +
                                  " candidates by alpha";
    }
    record.attempts.push_back(std::move(scored[i].attempt));
  }
  return record;
}

LoopCloser::ScoredCandidate LoopCloser::Score(
    int submap_index,
    int candidate_index,
    const LoopCandidate& candidate,
    const std::vector<KeyframeImage>& frames,
    LoopRecord* record) {
  const KeyframeImage& query = frames.at(candidate.query_frame);
  const int retrieved_keyframe =
      keyframes_.KeyframeOf(candidate.submap_index, candidate.frame_index);
  ScoredCandidate scored;
  LoopAttempt& attempt = scored.attempt;
  attempt.query_submap = submap_index;
  attempt.query_frame = candidate.query_frame;
  attempt.query_keyframe = query.keyframe_index;
  attempt.query_image = query.image_name;
  attempt.retrieved_submap = candidate.submap_index;
  attempt.retrieved_frame = candidate.frame_index;
  attempt.retrieved_keyframe = retrieved_keyframe;
  attempt.retrieved_image = keyframes_.at(retrieved_keyframe).name;
  attempt.distance = candidate.distance;
  Timer timer;
  scored.retrieved = keyframes_.Load(retrieved_keyframe);
  timings_->image_reading_s += timer.ElapsedSeconds();
  timer.Restart();
  // One network pass gives the pair's prediction and its score.
  const int candidates_per_submap =
      options_.retrieval.max_loops * options_.lc_rerank_topk;
  const int loop_index =
      kLoopSubmapBase + submap_index * candidates_per_submap + candidate_index;
  PredictorTiming timing;
  scored.pair =
      predictor_.PredictLoopPair(query, scored.retrieved, loop_index, &timing);
  scored.pair.submap.submap_index = loop_index;
  scored.pair.submap.is_loop_closure = true;
  attempt.alpha = scored.pair.alpha;
  if (!std::isfinite(attempt.alpha)) attempt.alpha = 0.0;
  if (attempt.alpha < options_.match_threshold) {
    attempt.outcome = "rejected: alpha below --match_threshold " +
                      FormatFixed(options_.match_threshold, 3);
  }
  const double seconds = timer.ElapsedSeconds();
  record->verification_s += seconds;
  timings_->verification_s += seconds;
  return scored;
}

void LoopCloser::Pass(ScoredCandidate* scored,
                      const std::vector<KeyframeImage>& frames,
                      LoopRecord* record) {
  const Timer timer;
  LoopAttempt& attempt = scored->attempt;
  const KeyframeImage& query = frames.at(attempt.query_frame);
  SubmapPrediction& loop_submap = scored->pair.submap;
  std::vector<std::string> fallbacks;
  FinalizePrediction(options_,
                     keyframes_,
                     {&query, &scored->retrieved},
                     &loop_submap,
                     &fallbacks);
  for (const std::string& fallback : fallbacks) {
    record->fallbacks.push_back("loop pair: " + fallback);
    LogWarning("submap " + std::to_string(record->submap_index) +
               ", loop pair: " + fallback);
  }
  attempt.loop_submap_index = loop_submap.submap_index;
  record->pairs.push_back(std::move(loop_submap));
  const double seconds = timer.ElapsedSeconds();
  record->verification_s += seconds;
  timings_->verification_s += seconds;
}

std::vector<LoopAttempt> LoopCloser::Apply(const SubmapPrediction& query_submap,
                                           const LoopRecord& loops,
                                           SubmapSummary* summary) {
  std::vector<LoopAttempt> attempts = loops.attempts;
  size_t next_pair = 0;
  for (LoopAttempt& attempt : attempts) {
    if (!attempt.outcome.empty()) continue;
    const SubmapPrediction& pair = loops.pairs.at(next_pair++);
    try {
      AddToGraph(pair, attempt, query_submap, summary);
      attempt.accepted = true;
      attempt.outcome = "accepted";
    } catch (const InputError& error) {
      // The graph validates before it changes anything, so a refused loop
      // leaves no trace.
      attempt.loop_submap_index = -1;
      attempt.outcome =
          std::string("rejected by the back end: ") + error.what();
    }
  }
  return attempts;
}

void LoopCloser::AddToGraph(const SubmapPrediction& loop_submap,
                            const LoopAttempt& attempt,
                            const SubmapPrediction& query_submap,
                            SubmapSummary* summary) {
  Timer timer;
  const FramePrediction retrieved =
      ReadCachedFrame(SubmapCachePath(cache_dir_, attempt.retrieved_submap),
                      attempt.retrieved_frame);
  timings_->cache_s += timer.ElapsedSeconds();
  timer.Restart();
  const LoopLink query_link{
      graph_.NodeOf(query_submap.submap_index, attempt.query_frame),
      &query_submap.frames.at(attempt.query_frame)};
  const LoopLink retrieved_link{
      graph_.NodeOf(attempt.retrieved_submap, attempt.retrieved_frame),
      &retrieved};
  const SubmapUpdate update =
      graph_.AddLoopClosureSubmap(loop_submap, query_link, retrieved_link);
  timings_->optimisation_s += timer.ElapsedSeconds();
  summary->loop_solves.push_back(update.solve);
}

}  // namespace vggt_slam
