// The attention "match score" that verifies a loop closure (METHOD.md §5,
// VGGT-SLAM 2.0): how strongly image 2's patch queries attend to image 1's
// patch keys, relative to image 1's own self-attention.
#pragma once

#include <string>
#include <vector>

namespace vggt_slam {

// q and k of one global-attention block for a 2-frame input, as they enter
// the attention product: (heads, 2 * tokens_per_frame, head_dim), row-major.
// Frame f occupies tokens [f * tokens_per_frame, (f + 1) * tokens_per_frame);
// within a frame the first patch_start tokens are camera/register tokens.
struct AttentionQk {
  int num_heads = 0;
  int tokens_per_frame = 0;
  int patch_start = 0;
  int head_dim = 0;
  std::vector<float> q, k;
};

struct MatchScoreOptions {
  // Fraction of image-1 key tokens whose gamma enters the mean (the largest
  // ceil(top_fraction * n)).
  double top_fraction = 0.25;

  bool Check(std::string* why) const;
};

struct MatchScore {
  double alpha = 0.0;         // mean of the largest gammas
  std::vector<double> gamma;  // per image-1 patch key, row-major patch order
};

// Averages q and k over heads, keeps patch tokens, and with
// A21 = softmax(Q2 K1^T / sqrt(head_dim)) and A11 = softmax(Q1 K1^T /
// sqrt(head_dim)) (rows = queries) returns gamma_t = max_q A21[q, t] /
// max_q A11[q, t] and alpha. Computed in double. Throws InputError when the
// layout is inconsistent.
MatchScore ComputeMatchScore(const AttentionQk& qk,
                             const MatchScoreOptions& options = {});

}  // namespace vggt_slam
