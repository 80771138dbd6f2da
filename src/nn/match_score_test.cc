#include "vggt_slam/nn/match_score.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/statistics.h"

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

MatchScoreOptions Paper() {
  MatchScoreOptions options;
  options.formula = MatchFormula::kPaper;
  return options;
}

TEST(MatchScoreTest, PaperIdenticalQueriesGiveGammaOne) {
  AttentionQk qk = RandomQk(3, 2, 6, 4, 1);
  // Frame 1's queries equal frame 0's: A21 == A11, so every gamma is 1.
  for (int h = 0; h < 3; ++h) {
    for (int t = 0; t < qk.tokens_per_frame; ++t) {
      for (int d = 0; d < 4; ++d) {
        At(qk, qk.q, h, qk.tokens_per_frame + t, d) = At(qk, qk.q, h, t, d);
      }
    }
  }
  const MatchScore score = ComputeMatchScore(qk, Paper());
  ASSERT_EQ(score.gamma.size(), 6u);
  for (double g : score.gamma) EXPECT_NEAR(g, 1.0, 1e-12);
  EXPECT_NEAR(score.alpha, 1.0, 1e-12);
}

TEST(MatchScoreTest, PaperMatchesDirectComputationOnOneHead) {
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
  MatchScoreOptions options = Paper();
  options.top_fraction = 0.5;  // ceil(0.5 * 2) = 1: the larger gamma
  const MatchScore score = ComputeMatchScore(qk, options);
  EXPECT_NEAR(score.gamma[0], gamma0, 1e-12);
  EXPECT_NEAR(score.gamma[1], gamma1, 1e-12);
  EXPECT_NEAR(score.alpha, std::max(gamma0, gamma1), 1e-12);
  options.top_fraction = 1.0;
  EXPECT_NEAR(
      ComputeMatchScore(qk, options).alpha, (gamma0 + gamma1) / 2, 1e-12);
}

TEST(MatchScoreTest, PaperAveragesOverHeadsBeforeTheProduct) {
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
  const MatchScore a = ComputeMatchScore(one, Paper()),
                   b = ComputeMatchScore(two, Paper());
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
  options = {};
  options.percentile = 100.5;
  EXPECT_THROW(ComputeMatchScore(RandomQk(2, 1, 4, 3, 5), options), InputError);
}

TEST(MatchScoreTest, FormulaNamesRoundTrip) {
  EXPECT_EQ(MatchScoreOptions().formula, MatchFormula::kReleased);
  EXPECT_EQ(kDefaultMatchLayer, 21);
  for (MatchFormula formula : {MatchFormula::kReleased, MatchFormula::kPaper}) {
    EXPECT_EQ(ParseMatchFormula(MatchFormulaName(formula)), formula);
  }
  EXPECT_STREQ(MatchFormulaName(MatchFormula::kReleased), "released");
  try {
    ParseMatchFormula("literal");
    ADD_FAILURE() << "accepted an unknown formula";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("--match_formula"),
              std::string::npos);
  }
}

// One head with head_dim 1 and no special tokens, where the released
// formula can be written out by hand.
TEST(MatchScoreTest, ReleasedMatchesDirectComputationOnOneHead) {
  AttentionQk qk;
  qk.num_heads = 1;
  qk.tokens_per_frame = 2;
  qk.patch_start = 0;
  qk.head_dim = 1;
  qk.q = {1.0f, 2.0f, 0.5f, -1.0f};  // frame 0: 1, 2; frame 1: 0.5, -1
  qk.k = {3.0f, -1.0f, 9.0f, 9.0f};  // image-1 keys 3, -1 (frame 1 unused)
  // P[t, j] = softmax over the 4 queries of q_j * k_t (no scaling).
  const std::vector<double> queries = {1.0, 2.0, 0.5, -1.0};
  const std::vector<double> keys = {3.0, -1.0};
  double p[2][4];
  for (int t = 0; t < 2; ++t) {
    double sum = 0.0;
    for (int j = 0; j < 4; ++j) sum += std::exp(queries[j] * keys[t]);
    for (int j = 0; j < 4; ++j) p[t][j] = std::exp(queries[j] * keys[t]) / sum;
  }
  double expected[2];
  for (int j = 0; j < 2; ++j) {
    expected[j] = 0.0;
    for (int t = 0; t < 2; ++t) {
      const double m = std::max(p[t][0], p[t][1]);
      expected[j] = std::max(expected[j], p[t][2 + j] / (m + 1e-8));
    }
  }
  const MatchScore score = ComputeMatchScore(qk);
  ASSERT_EQ(score.ratio.size(), 2u);
  EXPECT_TRUE(score.gamma.empty());
  EXPECT_NEAR(score.ratio[0], expected[0], 1e-12);
  EXPECT_NEAR(score.ratio[1], expected[1], 1e-12);
  // Two ratios: the 75th percentile lies between them, only the larger stays.
  EXPECT_NEAR(score.alpha, std::max(expected[0], expected[1]), 1e-12);
  MatchScoreOptions all;
  all.percentile = 0.0;
  EXPECT_NEAR(
      ComputeMatchScore(qk, all).alpha, (expected[0] + expected[1]) / 2, 1e-12);
}

// The fixture pairs of ../shared/fixtures/vggt (README §2f, §2g), from the
// stored q/k (independent of our network).
class MatchScoreFixtureTest : public ::testing::TestWithParam<std::string> {
 protected:
  static std::filesystem::path Fixture(const std::string& name) {
    return testing::SharedPath("fixtures/vggt/" + name);
  }
  static nlohmann::json Json(const std::string& name) {
    std::ifstream file(Fixture(name));
    return nlohmann::json::parse(file);
  }
  static AttentionQk StoredQk(const SafetensorsFile& io,
                              const std::string& prefix) {
    AttentionQk qk;
    qk.num_heads = 4;
    qk.tokens_per_frame = 33;
    qk.patch_start = 5;
    qk.head_dim = 16;
    for (const auto& [name, out] :
         {std::pair{".q", &qk.q}, std::pair{".k", &qk.k}}) {
      const TensorView& view = io.Get(prefix + name);
      const auto* data = reinterpret_cast<const float*>(view.data);
      out->assign(data, data + view.NumElements());
    }
    return qk;
  }
};

TEST_P(MatchScoreFixtureTest, BothFormulasOfEveryGlobalBlock) {
  const std::string pair = GetParam();
  const auto io = SafetensorsFile::Open(Fixture("attn_tiny.io.safetensors"));
  const nlohmann::json upstream = Json("attn_tiny.upstream.json");
  const nlohmann::json paper = Json("attn_tiny.json");
  for (int block = 0; block < 24; ++block) {
    const AttentionQk qk =
        StoredQk(*io, pair + ".global." + std::to_string(block));
    const MatchScore released = ComputeMatchScore(qk);
    EXPECT_NEAR(released.alpha,
                upstream["alpha_per_block"][pair][block].get<double>(),
                1e-5)
        << pair << " block " << block;
    EXPECT_NEAR(ComputeMatchScore(qk, Paper()).alpha,
                paper["alpha_per_block"][pair][block].get<double>(),
                1e-5)
        << pair << " block " << block;
    if (block == kDefaultMatchLayer) {
      const nlohmann::json& ratios = upstream["ratio_block_21"][pair];
      ASSERT_EQ(released.ratio.size(), ratios.size());
      for (size_t j = 0; j < ratios.size(); ++j) {
        EXPECT_NEAR(released.ratio[j], ratios[j].get<double>(), 1e-5)
            << pair << " query " << j;
      }
      EXPECT_NEAR(
          released.alpha, upstream["alpha_block_21"][pair].get<double>(), 1e-5);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Pairs,
                         MatchScoreFixtureTest,
                         ::testing::Values("identical", "unrelated"));

}  // namespace
}  // namespace vggt_slam
