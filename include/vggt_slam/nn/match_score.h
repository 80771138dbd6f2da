// The attention "match score" alpha that verifies a loop closure (METHOD.md
// §5, VGGT-SLAM 2.0): how strongly image 2 takes part in the attention of
// image 1's patch keys, relative to image 1 itself. Two formulas:
//  * kReleased (default): the authors' released code (their VGGT fork's
//    get_similarity), on which the 0.85 threshold was tuned;
//  * kPaper: the paper's equation read literally.
// Both are computed in double from the captured float32 q/k.
#pragma once

#include <string>
#include <vector>

namespace vggt_slam {

// Default global-attention block of the match score: index 21, 0-based into
// the aggregator's global blocks (the paper's "layer 22" counts from 1; the
// authors' fork uses target_layer=21).
inline constexpr int kDefaultMatchLayer = 21;

// q and k of one global-attention block for a 2-frame input, as they enter
// the attention product (after q/k-norm and RoPE, not scaled by
// 1/sqrt(head_dim)): (heads, 2 * tokens_per_frame, head_dim), row-major.
// Frame f occupies tokens [f * tokens_per_frame, (f + 1) * tokens_per_frame);
// within a frame the first patch_start tokens are camera/register tokens.
struct AttentionQk {
  int num_heads = 0;
  int tokens_per_frame = 0;
  int patch_start = 0;
  int head_dim = 0;
  std::vector<float> q, k;
};

enum class MatchFormula {
  kReleased,  // the authors' released code (fixtures/vggt/README.md §2g)
  kPaper,     // the paper's equation (fixtures/vggt/README.md §2f)
};
// "released" | "paper"; throws InputError naming --match_formula otherwise.
MatchFormula ParseMatchFormula(const std::string& name);
const char* MatchFormulaName(MatchFormula formula);

struct MatchScoreOptions {
  // Which formula computes alpha.
  MatchFormula formula = MatchFormula::kReleased;
  // kReleased: alpha averages the ratios at or above this percentile of all
  // ratios (numpy's linear interpolation; ties can keep more).
  double percentile = 75.0;
  // kPaper: fraction of image-1 key tokens whose gamma enters the mean (the
  // largest ceil(top_fraction * n)).
  double top_fraction = 0.25;

  bool Check(std::string* why) const;
};

struct MatchScore {
  double alpha = 0.0;
  // kPaper: gamma per image-1 patch key, row-major patch order; empty for
  // kReleased.
  std::vector<double> gamma;
  // kReleased: ratio per image-2 query token (its tokens_per_frame tokens,
  // camera/register tokens first, then the patches row-major); empty for
  // kPaper.
  std::vector<double> ratio;
};

// kReleased (METHOD.md §5): keys = image-1 patch tokens, queries = all
// 2 * tokens_per_frame tokens. Per head the logits q.k (no 1/sqrt(d)) are
// soft-maxed over the queries for each key and averaged over heads into
// P[t, j]; m_t = max over image-1 queries of P[t, .]; for each image-2 query
// j, ratio_j = max over keys t of P[t, T + j] / (m_t + 1e-8); alpha = mean of
// the ratio_j >= NumpyPercentile(ratio, percentile).
//
// kPaper: averages q and k over heads, keeps patch tokens, and with
// A21 = softmax(Q2 K1^T / sqrt(head_dim)) and A11 = softmax(Q1 K1^T /
// sqrt(head_dim)) (rows = queries, softmax over image-1 keys) returns
// gamma_t = max_q A21[q, t] / max_q A11[q, t] and alpha = mean of the
// largest ceil(top_fraction * n) gammas.
//
// Throws InputError when the options are invalid or the layout is
// inconsistent.
MatchScore ComputeMatchScore(const AttentionQk& qk,
                             const MatchScoreOptions& options = {});

}  // namespace vggt_slam
