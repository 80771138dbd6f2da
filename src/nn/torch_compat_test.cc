// The explicit attention of libtorch 1.13 builds against the textbook
// formula in double precision, on shapes that take each of its paths: whole
// slices grouped under the score budget (with a partial last group), and
// query chunks of one slice (with a partial last chunk).
#include "torch_compat.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace vggt_slam::nn {
namespace {

// The torch wheels export statically linked copies of libstdc++'s
// std::filesystem; nn's link options make the executable bind to
// libstdc++.so instead, without which this call jumped to address 0.
TEST(TorchWheelLinkTest, FilesystemCallsBindToLibstdcxx) {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / "vggt_slam_fs_link_test";
  fs::create_directories(root / "a" / "b");
  std::ofstream(root / "a" / "b" / "file.txt") << "x";
  EXPECT_EQ(fs::remove_all(root), 4u);
  EXPECT_FALSE(fs::exists(root));
}

at::Tensor Reference(const at::Tensor& q,
                     const at::Tensor& k,
                     const at::Tensor& v) {
  const at::Tensor qd = q.to(at::kDouble), kd = k.to(at::kDouble),
                   vd = v.to(at::kDouble);
  const double scale = 1.0 / std::sqrt(static_cast<double>(q.size(-1)));
  return at::matmul(
      at::softmax(at::matmul(qd, kd.transpose(-2, -1)) * scale, -1), vd);
}

double MaxAbsDiff(const at::Tensor& a, const at::Tensor& b) {
  return (a.to(at::kDouble) - b.to(at::kDouble)).abs().max().item<double>();
}

struct Shape {
  int64_t batch, heads, tokens, head_dim;
};

class ExplicitAttentionTest : public ::testing::TestWithParam<Shape> {};

TEST_P(ExplicitAttentionTest, EqualsTheFormula) {
  const Shape shape = GetParam();
  at::manual_seed(3);
  const auto options = at::TensorOptions().dtype(at::kFloat);
  const at::Tensor q = at::randn(
      {shape.batch, shape.heads, shape.tokens, shape.head_dim}, options);
  const at::Tensor k = at::randn_like(q), v = at::randn_like(q);
  const at::Tensor out = ExplicitAttention(q, k, v);
  ASSERT_EQ(out.sizes(), q.sizes());
  EXPECT_LT(MaxAbsDiff(out, Reference(q, k, v)), 2e-6);
  // Low precision keeps its dtype and stays close.
  const at::Tensor low = ExplicitAttention(
      q.to(at::kBFloat16), k.to(at::kBFloat16), v.to(at::kBFloat16));
  EXPECT_EQ(low.scalar_type(), at::kBFloat16);
  EXPECT_LT(MaxAbsDiff(low, Reference(q, k, v)), 0.1);
}

// 1,000 tokens: 4,194 queries fit the budget, so slices go 4 at a time and
// 2 x 5 = 10 slices end with a group of 2. 2,500 tokens: 1,677 queries per
// chunk, so each slice takes one full and one partial chunk.
INSTANTIATE_TEST_SUITE_P(Paths,
                         ExplicitAttentionTest,
                         ::testing::Values(Shape{2, 5, 1000, 8},
                                           Shape{1, 2, 2500, 8},
                                           Shape{3, 1, 7, 4}));

TEST(ExplicitAttentionTest, ChunkSizesAreThoseTheShapesAssume) {
  EXPECT_EQ(kAttentionScoreBudgetBytes / (1000 * 4) / 1000, 4);
  EXPECT_LT(kAttentionScoreBudgetBytes / (2500 * 4), 2500);
  EXPECT_GT(2 * (kAttentionScoreBudgetBytes / (2500 * 4)), 2500);
}

}  // namespace
}  // namespace vggt_slam::nn
