#include "vggt_slam/nn/match_score.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/statistics.h"

namespace vggt_slam {
namespace {

// Head-averaged patch vectors of one frame: (num_patches, head_dim).
std::vector<double> HeadMeanPatches(const AttentionQk& qk,
                                    const std::vector<float>& values,
                                    int frame) {
  const int num_patches = qk.tokens_per_frame - qk.patch_start;
  const size_t num_tokens = 2 * static_cast<size_t>(qk.tokens_per_frame);
  std::vector<double> mean(static_cast<size_t>(num_patches) * qk.head_dim, 0.0);
  for (int h = 0; h < qk.num_heads; ++h) {
    for (int p = 0; p < num_patches; ++p) {
      const size_t token =
          static_cast<size_t>(frame) * qk.tokens_per_frame + qk.patch_start + p;
      const float* row = values.data() + (h * num_tokens + token) * qk.head_dim;
      for (int d = 0; d < qk.head_dim; ++d) {
        mean[static_cast<size_t>(p) * qk.head_dim + d] += row[d];
      }
    }
  }
  for (double& v : mean) v /= qk.num_heads;
  return mean;
}

// Column-wise maxima of the row-softmax of queries * keys^T * scale.
std::vector<double> MaxAttentionPerKey(const std::vector<double>& queries,
                                       const std::vector<double>& keys,
                                       int dim,
                                       double scale) {
  const size_t num_queries = queries.size() / dim;
  const size_t num_keys = keys.size() / dim;
  std::vector<double> best(num_keys, 0.0);
  std::vector<double> row(num_keys);
  for (size_t q = 0; q < num_queries; ++q) {
    double row_max = -INFINITY;
    for (size_t t = 0; t < num_keys; ++t) {
      double dot = 0.0;
      for (int d = 0; d < dim; ++d) {
        dot += queries[q * dim + d] * keys[t * dim + d];
      }
      row[t] = dot * scale;
      row_max = std::max(row_max, row[t]);
    }
    double sum = 0.0;
    for (double& v : row) {
      v = std::exp(v - row_max);
      sum += v;
    }
    for (size_t t = 0; t < num_keys; ++t) {
      best[t] = std::max(best[t], row[t] / sum);
    }
  }
  return best;
}

// The authors' get_similarity (fixtures/vggt/README.md §2g): softmax over
// all queries of both frames for each image-1 patch key, mean over heads,
// then per image-2 query the largest ratio to the key's best image-1 query.
MatchScore ReleasedScore(const AttentionQk& qk, double percentile) {
  const int tokens = qk.tokens_per_frame;
  const int num_keys = tokens - qk.patch_start;
  const size_t num_queries = 2 * static_cast<size_t>(tokens);
  const int dim = qk.head_dim;
  // P[t, j], head-averaged probabilities: (num_keys, num_queries).
  std::vector<double> probability(num_keys * num_queries, 0.0);
  std::vector<double> logits(num_queries);
  for (int h = 0; h < qk.num_heads; ++h) {
    const float* q = qk.q.data() + h * num_queries * dim;
    const float* k = qk.k.data() + h * num_queries * dim;
    for (int t = 0; t < num_keys; ++t) {
      const float* key = k + static_cast<size_t>(qk.patch_start + t) * dim;
      double logit_max = -INFINITY;
      for (size_t j = 0; j < num_queries; ++j) {
        double dot = 0.0;
        for (int d = 0; d < dim; ++d) {
          dot += static_cast<double>(q[j * dim + d]) * key[d];
        }
        logits[j] = dot;
        logit_max = std::max(logit_max, dot);
      }
      double sum = 0.0;
      for (double& v : logits) {
        v = std::exp(v - logit_max);
        sum += v;
      }
      double* row = probability.data() + t * num_queries;
      for (size_t j = 0; j < num_queries; ++j) row[j] += logits[j] / sum;
    }
  }
  for (double& v : probability) v /= qk.num_heads;
  std::vector<double> self_max(num_keys, 0.0);
  for (int t = 0; t < num_keys; ++t) {
    const double* row = probability.data() + t * num_queries;
    self_max[t] = *std::max_element(row, row + tokens);
  }
  MatchScore score;
  score.ratio.assign(tokens, 0.0);
  for (int j = 0; j < tokens; ++j) {
    double best = -INFINITY;
    for (int t = 0; t < num_keys; ++t) {
      const double p = probability[t * num_queries + tokens + j];
      best = std::max(best, p / (self_max[t] + 1e-8));
    }
    score.ratio[j] = best;
  }
  score.alpha = MeanAtOrAbovePercentile(score.ratio, percentile);
  return score;
}

// The paper's equation read literally (fixtures/vggt/README.md §2f).
MatchScore PaperScore(const AttentionQk& qk, double top_fraction) {
  const std::vector<double> q1 = HeadMeanPatches(qk, qk.q, 0);
  const std::vector<double> k1 = HeadMeanPatches(qk, qk.k, 0);
  const std::vector<double> q2 = HeadMeanPatches(qk, qk.q, 1);
  const double scale = 1.0 / std::sqrt(static_cast<double>(qk.head_dim));
  const std::vector<double> cross =
      MaxAttentionPerKey(q2, k1, qk.head_dim, scale);
  const std::vector<double> self =
      MaxAttentionPerKey(q1, k1, qk.head_dim, scale);
  MatchScore score;
  score.gamma.resize(cross.size());
  for (size_t t = 0; t < cross.size(); ++t) {
    score.gamma[t] = cross[t] / self[t];
  }
  std::vector<double> sorted = score.gamma;
  const size_t count = static_cast<size_t>(
      std::ceil(top_fraction * static_cast<double>(sorted.size())));
  std::partial_sort(sorted.begin(),
                    sorted.begin() + count,
                    sorted.end(),
                    std::greater<double>());
  double sum = 0.0;
  for (size_t i = 0; i < count; ++i) sum += sorted[i];
  score.alpha = sum / static_cast<double>(count);
  return score;
}

}  // namespace

MatchFormula ParseMatchFormula(const std::string& name) {
  if (name == "released") return MatchFormula::kReleased;
  if (name == "paper") return MatchFormula::kPaper;
  VGGT_SLAM_THROW_INPUT("--match_formula: unknown value '"
                        << name << "'; valid: released, paper");
}

const char* MatchFormulaName(MatchFormula formula) {
  return formula == MatchFormula::kReleased ? "released" : "paper";
}

bool MatchScoreOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(
      top_fraction > 0.0 && top_fraction <= 1.0, top_fraction, "in (0, 1]");
  VGGT_SLAM_CHECK_OPTION(
      percentile >= 0.0 && percentile <= 100.0, percentile, "in [0, 100]");
  return true;
}

MatchScore ComputeMatchScore(const AttentionQk& qk,
                             const MatchScoreOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("match score: " << why);
  const size_t expected =
      static_cast<size_t>(qk.num_heads) * 2 * qk.tokens_per_frame * qk.head_dim;
  if (qk.num_heads <= 0 || qk.head_dim <= 0 ||
      qk.patch_start >= qk.tokens_per_frame || qk.patch_start < 0 ||
      qk.q.size() != expected || qk.k.size() != expected) {
    VGGT_SLAM_THROW_INPUT("match score: q/k of "
                          << qk.q.size() << "/" << qk.k.size()
                          << " values do not fit " << qk.num_heads
                          << " heads x 2 frames x " << qk.tokens_per_frame
                          << " tokens x " << qk.head_dim << " dims");
  }
  return options.formula == MatchFormula::kReleased
             ? ReleasedScore(qk, options.percentile)
             : PaperScore(qk, options.top_fraction);
}

}  // namespace vggt_slam
