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

void LoopCloser::Verify(const std::vector<LoopCandidate>& candidates,
                        const std::vector<KeyframeImage>& live,
                        SubmapRecord* record,
                        SubmapSummary* summary) {
  if (options_.lc_rerank_topk == 1) {
    // Each candidate on its own, in retrieval order.
    for (const LoopCandidate& candidate : candidates) {
      ScoredCandidate scored = Score(candidate, live, record);
      if (scored.attempt.outcome.empty()) {
        Accept(&scored, live, record, summary);
      }
      record->loops.push_back(std::move(scored.attempt));
    }
  } else {
    // Re-ranking (paper §IV-C): all candidates scored, the best max_loops by
    // alpha among those passing the threshold kept (ties: retrieval order),
    // added in retrieval order.
    std::vector<ScoredCandidate> scored;
    for (const LoopCandidate& candidate : candidates) {
      scored.push_back(Score(candidate, live, record));
    }
    std::vector<size_t> passing;
    for (size_t i = 0; i < scored.size(); ++i) {
      if (scored[i].attempt.outcome.empty()) passing.push_back(i);
    }
    std::stable_sort(passing.begin(), passing.end(), [&](size_t a, size_t b) {
      return scored[a].attempt.alpha > scored[b].attempt.alpha;
    });
    const size_t keep = std::min(
        passing.size(), static_cast<size_t>(options_.retrieval.max_loops));
    std::vector<bool> chosen(scored.size(), false);
    for (size_t r = 0; r < keep; ++r) chosen[passing[r]] = true;
    for (size_t i = 0; i < scored.size(); ++i) {
      if (chosen[i]) {
        Accept(&scored[i], live, record, summary);
      } else if (scored[i].attempt.outcome.empty()) {
        scored[i].attempt.outcome =
            "rejected: re-ranked below the best " +
            std::to_string(options_.retrieval.max_loops) + " of " +
            std::to_string(scored.size()) + " candidates by alpha";
      }
      record->loops.push_back(std::move(scored[i].attempt));
    }
  }
  CountAccepted(*record);
}

LoopCloser::ScoredCandidate LoopCloser::Score(
    const LoopCandidate& candidate,
    const std::vector<KeyframeImage>& live,
    SubmapRecord* record) {
  const int k = record->prediction.submap_index;
  const KeyframeImage& query = live.at(candidate.query_frame);
  const int retrieved_keyframe =
      keyframes_.KeyframeOf(candidate.submap_index, candidate.frame_index);
  ScoredCandidate scored;
  LoopAttempt& attempt = scored.attempt;
  attempt.query_submap = k;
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
  // One network pass gives the pair's prediction and its score; the index is
  // the one the loop gets when it is the next accepted.
  PredictorTiming timing;
  scored.pair = predictor_.PredictLoopPair(
      query, scored.retrieved, NextLoopIndex(*record), &timing);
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

void LoopCloser::Accept(ScoredCandidate* scored,
                        const std::vector<KeyframeImage>& live,
                        SubmapRecord* record,
                        SubmapSummary* summary) {
  const Timer timer;
  const int k = record->prediction.submap_index;
  LoopAttempt& attempt = scored->attempt;
  const KeyframeImage& query = live.at(attempt.query_frame);
  SubmapPrediction& loop_submap = scored->pair.submap;
  const int loop_index = NextLoopIndex(*record);
  loop_submap.submap_index = loop_index;
  loop_submap.is_loop_closure = true;
  std::vector<std::string> fallbacks;
  FinalizePrediction(options_,
                     keyframes_,
                     {&query, &scored->retrieved},
                     &loop_submap,
                     &fallbacks);
  for (const std::string& fallback : fallbacks) {
    record->fallbacks.push_back("loop pair: " + fallback);
    LogWarning("submap " + std::to_string(k) + ", loop pair: " + fallback);
  }
  attempt.loop_submap_index = loop_index;
  try {
    AddToGraph(loop_submap, attempt, record->prediction, summary);
    attempt.accepted = true;
    attempt.outcome = "accepted";
    record->loop_submaps.push_back(std::move(loop_submap));
  } catch (const InputError& error) {
    // The graph validates before it changes anything, so a refused loop
    // leaves no trace.
    attempt.loop_submap_index = -1;
    attempt.outcome = std::string("rejected by the back end: ") + error.what();
  }
  const double seconds = timer.ElapsedSeconds();
  record->verification_s += seconds;
  timings_->verification_s += seconds;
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

void LoopCloser::Replay(const SubmapRecord& record, SubmapSummary* summary) {
  size_t next_loop = 0;
  for (const LoopAttempt& attempt : record.loops) {
    if (attempt.accepted) {
      AddToGraph(record.loop_submaps.at(next_loop++),
                 attempt,
                 record.prediction,
                 summary);
    }
  }
  CountAccepted(record);
}

int LoopCloser::NextLoopIndex(const SubmapRecord& record) const {
  return kLoopSubmapBase + num_accepted_ +
         static_cast<int>(record.loop_submaps.size());
}

void LoopCloser::CountAccepted(const SubmapRecord& record) {
  for (const LoopAttempt& attempt : record.loops) {
    if (attempt.accepted) ++num_accepted_;
  }
}

}  // namespace vggt_slam
