// Sparse Cholesky factorisation of a symmetric positive definite matrix made
// of dense 15x15 blocks (one SL(4) tangent per graph node), private to the
// backend: the linear solver of SubmapGraph's Levenberg-Marquardt.
//
// Why not CHOLMOD or Eigen's simplicial LDL^T: on the normal equations of a
// 1,667-node loop graph (25,005 unknowns) they take 22 and 19 ms per
// numeric factorisation here, scalar column by column; the block
// elimination with the same kind of ordering (approximate minimum degree on
// the block graph) takes a few ms, the fill being a handful of blocks where
// loops join.
//
// Usage:
//   BlockCholesky cholesky;
//   cholesky.Analyze(num_blocks, pairs);  // once per sparsity pattern
//   cholesky.SetZero();
//   cholesky.Diagonal(i) += ...;  cholesky.OffDiagonal(pair_index) += ...;
//   if (cholesky.Factorize(damping)) cholesky.Solve(rhs, &x);
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

namespace vggt_slam {

class BlockCholesky {
 public:
  static constexpr int kBlockSize = 15;
  using Block = Eigen::Matrix<double, kBlockSize, kBlockSize>;

  // `pairs`: the off-diagonal blocks (i, j), i != j, that may be non-zero;
  // pair k is then written through OffDiagonal(k) as the block in row i,
  // column j (its transpose is the block (j, i)). Duplicates are allowed
  // and accumulate. Orders the blocks for little fill and lays out L.
  void Analyze(int num_blocks, const std::vector<std::pair<int, int>>& pairs);

  // Clears the matrix (not the factor) for a new assembly. Of a diagonal
  // block only the lower triangle is read.
  void SetZero();
  Block& Diagonal(int block) { return diagonal_[static_cast<size_t>(block)]; }
  const Block& Diagonal(int block) const {
    return diagonal_[static_cast<size_t>(block)];
  }
  // The block of pair `pair` (row i, column j as passed to Analyze).
  Block& OffDiagonal(int pair);

  // Factorises A + diag(damping) (damping: one value per unknown, may be
  // empty). False when that matrix is not numerically positive definite.
  bool Factorize(const Eigen::VectorXd& damping);
  // x = (A + diag(damping))^-1 rhs with the last successful factorisation.
  void Solve(const Eigen::VectorXd& rhs, Eigen::VectorXd* x) const;

  int num_blocks() const { return static_cast<int>(diagonal_.size()); }
  // Off-diagonal blocks of L (fill included), for tests and benchmarks.
  int num_factor_blocks() const { return static_cast<int>(rows_.size()); }

 private:
  // Blocks are stored in elimination order: position p holds original
  // block order_[p]. Column p of L below the diagonal has the blocks
  // rows_[column_start_[p] .. column_start_[p + 1]) (positions, ascending).
  std::vector<int> order_;
  std::vector<int> position_;  // inverse of order_
  std::vector<int> column_start_;
  std::vector<int> rows_;
  // Pair k -> slot in lower_ and whether it is stored transposed.
  std::vector<int> pair_slot_;
  std::vector<char> pair_transposed_;
  std::vector<Block> pair_values_;
  // A (diagonal blocks by original index), and L (by position).
  std::vector<Block> diagonal_;
  std::vector<Block> factor_diagonal_;
  std::vector<Block> lower_;

  int Slot(int row_position, int column_position) const;
};

}  // namespace vggt_slam
