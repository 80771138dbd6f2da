#include "block_cholesky.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

namespace vggt_slam {
namespace {

constexpr int kB = BlockCholesky::kBlockSize;

// A chain of `n` blocks closed by a few chords (like a trajectory with loop
// closures), assembled both as blocks and densely: A = J^T J + I.
struct TestSystem {
  int n = 0;
  std::vector<std::pair<int, int>> pairs;
  Eigen::MatrixXd dense;
};

TestSystem MakeSystem(int n, std::mt19937* random, BlockCholesky* cholesky) {
  TestSystem system;
  system.n = n;
  for (int i = 1; i < n; ++i) system.pairs.emplace_back(i, i - 1);
  for (int k = 0; k + 9 < n; k += 7) system.pairs.emplace_back(k, k + 9);
  system.pairs.emplace_back(n - 1, 0);
  system.pairs.emplace_back(n - 1, 0);  // a duplicate accumulates
  cholesky->Analyze(n, system.pairs);
  cholesky->SetZero();
  system.dense = Eigen::MatrixXd::Identity(n * kB, n * kB);
  for (int i = 0; i < n; ++i) {
    cholesky->Diagonal(i).diagonal().setOnes();
  }
  std::normal_distribution<double> normal;
  for (size_t k = 0; k < system.pairs.size(); ++k) {
    const auto [i, j] = system.pairs[k];
    // One factor per pair: residual = J_i x_i + J_j x_j.
    BlockCholesky::Block j_i;
    BlockCholesky::Block j_j;
    for (int e = 0; e < kB * kB; ++e) {
      j_i.data()[e] = normal(*random);
      j_j.data()[e] = normal(*random);
    }
    cholesky->Diagonal(i) += j_i.transpose() * j_i;
    cholesky->Diagonal(j) += j_j.transpose() * j_j;
    cholesky->OffDiagonal(static_cast<int>(k)) += j_i.transpose() * j_j;
    system.dense.block<kB, kB>(i * kB, i * kB) += j_i.transpose() * j_i;
    system.dense.block<kB, kB>(j * kB, j * kB) += j_j.transpose() * j_j;
    system.dense.block<kB, kB>(i * kB, j * kB) += j_i.transpose() * j_j;
    system.dense.block<kB, kB>(j * kB, i * kB) += j_j.transpose() * j_i;
  }
  return system;
}

TEST(BlockCholeskyTest, SolvesLikeADenseCholesky) {
  std::mt19937 random(3);
  BlockCholesky cholesky;
  const TestSystem system = MakeSystem(40, &random, &cholesky);
  Eigen::VectorXd damping(system.n * kB);
  for (Eigen::Index i = 0; i < damping.size(); ++i) damping[i] = 0.01 * i;
  const Eigen::VectorXd rhs = Eigen::VectorXd::LinSpaced(system.n * kB, -1, 2);
  // Only the lower triangle of a diagonal block counts.
  cholesky.Diagonal(3)(0, 5) = 1e9;
  ASSERT_TRUE(cholesky.Factorize(damping));
  Eigen::VectorXd x;
  cholesky.Solve(rhs, &x);
  Eigen::MatrixXd damped = system.dense;
  damped.diagonal() += damping;
  const Eigen::VectorXd expected = damped.llt().solve(rhs);
  EXPECT_LT((x - expected).norm(), 1e-10 * expected.norm());
  // Chords make fill, but far less than a dense factor.
  EXPECT_GT(cholesky.num_factor_blocks(), system.n - 1);
  EXPECT_LT(cholesky.num_factor_blocks(), 4 * system.n);
  // Without damping, after a fresh assembly-free refactorisation.
  ASSERT_TRUE(cholesky.Factorize(Eigen::VectorXd()));
  cholesky.Solve(rhs, &x);
  EXPECT_LT((x - system.dense.llt().solve(rhs)).norm(), 1e-10 * x.norm());
}

TEST(BlockCholeskyTest, RefusesAMatrixThatIsNotPositiveDefinite) {
  std::mt19937 random(4);
  BlockCholesky cholesky;
  MakeSystem(12, &random, &cholesky);
  Eigen::VectorXd damping = Eigen::VectorXd::Zero(12 * kB);
  damping[5 * kB + 3] = -1e6;
  EXPECT_FALSE(cholesky.Factorize(damping));
}

}  // namespace
}  // namespace vggt_slam
