#include "vggt_slam/nn/match_score.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// Two frames of `patches` patch tokens after `special` special tokens.
AttentionQk RandomQk(
    int heads, int special, int patches, int dim, unsigned seed) {
  AttentionQk qk;
  qk.num_heads = heads;
  qk.tokens_per_frame = special + patches;
  qk.patch_start = special;
  qk.head_dim = dim;
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  const size_t n = static_cast<size_t>(heads) * 2 * qk.tokens_per_frame * dim;
  for (size_t i = 0; i < n; ++i) {
    qk.q.push_back(normal(rng));
    qk.k.push_back(normal(rng));
  }
  return qk;
}

float& At(AttentionQk& qk, std::vector<float>& v, int head, int token, int d) {
  return v[(static_cast<size_t>(head) * 2 * qk.tokens_per_frame + token) *
               qk.head_dim +
           d];
}

TEST(MatchScoreTest, IdenticalQueriesGiveGammaOne) {
  AttentionQk qk = RandomQk(3, 2, 6, 4, 1);
  // Frame 1's queries equal frame 0's: A21 == A11, so every gamma is 1.
  for (int h = 0; h < 3; ++h) {
    for (int t = 0; t < qk.tokens_per_frame; ++t) {
      for (int d = 0; d < 4; ++d) {
        At(qk, qk.q, h, qk.tokens_per_frame + t, d) = At(qk, qk.q, h, t, d);
      }
    }
  }
  const MatchScore score = ComputeMatchScore(qk);
  ASSERT_EQ(score.gamma.size(), 6u);
  for (double g : score.gamma) EXPECT_NEAR(g, 1.0, 1e-12);
  EXPECT_NEAR(score.alpha, 1.0, 1e-12);
}

TEST(MatchScoreTest, MatchesDirectComputationOnOneHead) {
  // One head, head_dim 1, 2 patches, no special tokens: small enough to
  // write the softmaxes out by hand.
  AttentionQk qk;
  qk.num_heads = 1;
  qk.tokens_per_frame = 2;
  qk.patch_start = 0;
  qk.head_dim = 1;
  qk.q = {1.0f, 2.0f, 0.5f, -1.0f};  // frame 0: 1, 2; frame 1: 0.5, -1
  qk.k = {3.0f, -1.0f, 9.0f, 9.0f};  // image-1 keys 3, -1 (frame 1 unused)
  auto softmax_row = [](double q) {
    const double a = std::exp(q * 3.0), b = std::exp(q * -1.0);
    return std::pair{a / (a + b), b / (a + b)};
  };
  const auto s11 = softmax_row(1.0), s12 = softmax_row(2.0);
  const auto s21 = softmax_row(0.5), s22 = softmax_row(-1.0);
  const double gamma0 =
      std::max(s21.first, s22.first) / std::max(s11.first, s12.first);
  const double gamma1 =
      std::max(s21.second, s22.second) / std::max(s11.second, s12.second);
  MatchScoreOptions options;
  options.top_fraction = 0.5;  // ceil(0.5 * 2) = 1: the larger gamma
  const MatchScore score = ComputeMatchScore(qk, options);
  EXPECT_NEAR(score.gamma[0], gamma0, 1e-12);
  EXPECT_NEAR(score.gamma[1], gamma1, 1e-12);
  EXPECT_NEAR(score.alpha, std::max(gamma0, gamma1), 1e-12);
  options.top_fraction = 1.0;
  EXPECT_NEAR(
      ComputeMatchScore(qk, options).alpha, (gamma0 + gamma1) / 2, 1e-12);
}

TEST(MatchScoreTest, AveragesOverHeadsBeforeTheProduct) {
  AttentionQk one = RandomQk(1, 1, 5, 3, 7);
  // Two heads h and 2x - h average to the single head x.
  AttentionQk two = one;
  two.num_heads = 2;
  two.q.clear();
  two.k.clear();
  std::mt19937 rng(3);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<float> dq, dk;
  for (size_t i = 0; i < one.q.size(); ++i) {
    dq.push_back(normal(rng));
    dk.push_back(normal(rng));
  }
  for (size_t i = 0; i < one.q.size(); ++i) two.q.push_back(one.q[i] + dq[i]);
  for (size_t i = 0; i < one.q.size(); ++i) two.q.push_back(one.q[i] - dq[i]);
  for (size_t i = 0; i < one.k.size(); ++i) two.k.push_back(one.k[i] + dk[i]);
  for (size_t i = 0; i < one.k.size(); ++i) two.k.push_back(one.k[i] - dk[i]);
  const MatchScore a = ComputeMatchScore(one), b = ComputeMatchScore(two);
  for (size_t t = 0; t < a.gamma.size(); ++t) {
    EXPECT_NEAR(a.gamma[t], b.gamma[t], 1e-5);
  }
}

TEST(MatchScoreTest, RejectsInconsistentLayouts) {
  AttentionQk qk = RandomQk(2, 1, 4, 3, 5);
  qk.q.pop_back();
  EXPECT_THROW(ComputeMatchScore(qk), InputError);
  qk = RandomQk(2, 1, 4, 3, 5);
  qk.patch_start = qk.tokens_per_frame;
  EXPECT_THROW(ComputeMatchScore(qk), InputError);
  MatchScoreOptions options;
  options.top_fraction = 0.0;
  EXPECT_THROW(ComputeMatchScore(RandomQk(2, 1, 4, 3, 5), options), InputError);
}

}  // namespace
}  // namespace vggt_slam
