// LinearMap against at::linear, the reference it stands in for: every row
// count around its padding steps and past kFewRowsLinear, inputs of rank 1 to
// 3 and in the transposed layout an earlier LinearMap returns, with and
// without bias, at one and two threads.
#include "layers.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

namespace vggt_slam::nn {
namespace {

void ExpectSameAsLinear(const at::Tensor& x,
                        const at::Tensor& weight,
                        const at::Tensor& bias) {
  const at::Tensor expected = at::linear(x, weight, bias);
  const at::Tensor got = LinearMap(x, weight, bias);
  ASSERT_EQ(got.sizes(), expected.sizes()) << x.sizes();
  EXPECT_TRUE(got.is_contiguous()) << x.sizes();
  EXPECT_LT((got - expected).abs().max().item<float>(), 1e-5f) << x.sizes();
}

TEST(LinearMapTest, MatchesAtLinearForEveryRowCountRankAndLayout) {
  const int threads = at::get_num_threads();
  at::manual_seed(0);
  const at::Tensor weight = at::randn({48, 40});
  const at::Tensor bias = at::randn({48});
  for (const int num_threads : {1, 2}) {
    at::set_num_threads(num_threads);
    for (const int64_t rows :
         {1, 2, 3, 4, 5, 8, 9, 15, 16, 17, 31, 32, 33, 63, 64, 65}) {
      for (const at::Tensor& b : {bias, at::Tensor()}) {
        ExpectSameAsLinear(at::randn({rows, 40}), weight, b);
        ExpectSameAsLinear(at::randn({2, rows, 40}), weight, b);
        // x non-contiguous, as x^T row-major (MKL's slow layout).
        ExpectSameAsLinear(at::randn({40, rows}).t(), weight, b);
      }
    }
    ExpectSameAsLinear(at::randn({40}), weight, bias);
  }
  at::set_num_threads(threads);
}

}  // namespace
}  // namespace vggt_slam::nn
