#include "block_cholesky.h"

#include <Eigen/Cholesky>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>
#include <algorithm>

#include "vggt_slam/util/error.h"

namespace vggt_slam {

void BlockCholesky::Analyze(int num_blocks,
                            const std::vector<std::pair<int, int>>& pairs) {
  VGGT_SLAM_CHECK(num_blocks >= 0, "negative block count " << num_blocks);
  const size_t n = static_cast<size_t>(num_blocks);
  // Approximate minimum degree on the block graph (Eigen's port of AMD).
  std::vector<Eigen::Triplet<double>> pattern;
  for (const auto& [i, j] : pairs) {
    VGGT_SLAM_CHECK(
        i != j && i >= 0 && j >= 0 && i < num_blocks && j < num_blocks,
        "bad block pair (" << i << ", " << j << ")");
    pattern.emplace_back(i, j, 1.0);
    pattern.emplace_back(j, i, 1.0);
  }
  for (int i = 0; i < num_blocks; ++i) pattern.emplace_back(i, i, 1.0);
  Eigen::SparseMatrix<double> graph(num_blocks, num_blocks);
  graph.setFromTriplets(pattern.begin(), pattern.end());
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> permutation;
  Eigen::AMDOrdering<int>()(graph, permutation);
  order_.assign(permutation.indices().data(),
                permutation.indices().data() + num_blocks);
  position_.assign(n, 0);
  for (size_t p = 0; p < n; ++p)
    position_[static_cast<size_t>(order_[p])] = static_cast<int>(p);

  // Symbolic factorisation: the structure of column p of L is its own lower
  // neighbours plus those of its children in the elimination tree.
  std::vector<std::vector<int>> structure(n);
  for (const auto& [i, j] : pairs) {
    const int a = position_[static_cast<size_t>(i)];
    const int b = position_[static_cast<size_t>(j)];
    structure[static_cast<size_t>(std::min(a, b))].push_back(std::max(a, b));
  }
  std::vector<std::vector<int>> children(n);
  column_start_.assign(1, 0);
  rows_.clear();
  for (size_t p = 0; p < n; ++p) {
    std::vector<int>& rows = structure[p];
    for (int child : children[p]) {
      for (int row : structure[static_cast<size_t>(child)]) {
        if (row != static_cast<int>(p)) rows.push_back(row);
      }
    }
    std::sort(rows.begin(), rows.end());
    rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
    if (!rows.empty()) {
      children[static_cast<size_t>(rows.front())].push_back(
          static_cast<int>(p));
    }
    rows_.insert(rows_.end(), rows.begin(), rows.end());
    column_start_.push_back(static_cast<int>(rows_.size()));
  }
  pair_slot_.clear();
  pair_transposed_.clear();
  for (const auto& [i, j] : pairs) {
    const int a = position_[static_cast<size_t>(i)];
    const int b = position_[static_cast<size_t>(j)];
    pair_slot_.push_back(a > b ? Slot(a, b) : Slot(b, a));
    pair_transposed_.push_back(a > b ? 0 : 1);
  }
  pair_values_.assign(pairs.size(), Block::Zero());
  diagonal_.assign(n, Block::Zero());
  factor_diagonal_.assign(n, Block::Zero());
  lower_.assign(rows_.size(), Block::Zero());
}

void BlockCholesky::SetZero() {
  std::fill(diagonal_.begin(), diagonal_.end(), Block::Zero());
  std::fill(pair_values_.begin(), pair_values_.end(), Block::Zero());
}

BlockCholesky::Block& BlockCholesky::OffDiagonal(int pair) {
  return pair_values_[static_cast<size_t>(pair)];
}

int BlockCholesky::Slot(int row_position, int column_position) const {
  const auto begin =
      rows_.begin() + column_start_[static_cast<size_t>(column_position)];
  const auto end =
      rows_.begin() + column_start_[static_cast<size_t>(column_position) + 1];
  const auto found = std::lower_bound(begin, end, row_position);
  VGGT_SLAM_CHECK(found != end && *found == row_position,
                  "block (" << row_position << ", " << column_position
                            << ") is not in the symbolic factor");
  return static_cast<int>(found - rows_.begin());
}

bool BlockCholesky::Factorize(const Eigen::VectorXd& damping) {
  const size_t n = diagonal_.size();
  VGGT_SLAM_CHECK(
      damping.size() == 0 ||
          damping.size() == static_cast<Eigen::Index>(n * kBlockSize),
      "damping has " << damping.size() << " values for " << n * kBlockSize
                     << " unknowns");
  for (size_t p = 0; p < n; ++p) {
    const int block = order_[p];
    factor_diagonal_[p] = diagonal_[static_cast<size_t>(block)];
    if (damping.size() != 0) {
      factor_diagonal_[p].diagonal() +=
          damping.segment<kBlockSize>(block * kBlockSize);
    }
  }
  std::fill(lower_.begin(), lower_.end(), Block::Zero());
  for (size_t k = 0; k < pair_values_.size(); ++k) {
    Block& slot = lower_[static_cast<size_t>(pair_slot_[k])];
    if (pair_transposed_[k]) {
      slot += pair_values_[k].transpose();
    } else {
      slot += pair_values_[k];
    }
  }
  // Right-looking: factor column p, then update the blocks it reaches.
  for (size_t p = 0; p < n; ++p) {
    Eigen::LLT<Block> llt(factor_diagonal_[p]);
    if (llt.info() != Eigen::Success) return false;
    factor_diagonal_[p] = llt.matrixL();
    const int begin = column_start_[p];
    const int end = column_start_[p + 1];
    for (int s = begin; s < end; ++s) {
      llt.matrixU().solveInPlace<Eigen::OnTheRight>(
          lower_[static_cast<size_t>(s)]);
    }
    for (int s = begin; s < end; ++s) {
      const Block& l_s = lower_[static_cast<size_t>(s)];
      const int row = rows_[static_cast<size_t>(s)];
      // lazyProduct: at 15x15 Eigen's blocked GEMM (packing) costs more
      // than the arithmetic.
      factor_diagonal_[static_cast<size_t>(row)]
          .triangularView<Eigen::Lower>() -= l_s.lazyProduct(l_s.transpose());
      for (int t = begin; t < s; ++t) {
        lower_[static_cast<size_t>(Slot(row, rows_[static_cast<size_t>(t)]))] -=
            l_s.lazyProduct(lower_[static_cast<size_t>(t)].transpose());
      }
    }
  }
  return true;
}

void BlockCholesky::Solve(const Eigen::VectorXd& rhs,
                          Eigen::VectorXd* x) const {
  using Vector = Eigen::Matrix<double, kBlockSize, 1>;
  const size_t n = diagonal_.size();
  VGGT_SLAM_CHECK(rhs.size() == static_cast<Eigen::Index>(n * kBlockSize),
                  "rhs has " << rhs.size() << " values for " << n * kBlockSize
                             << " unknowns");
  std::vector<Vector> y(n);
  for (size_t p = 0; p < n; ++p) {
    y[p] = rhs.segment<kBlockSize>(order_[p] * kBlockSize);
  }
  for (size_t p = 0; p < n; ++p) {
    factor_diagonal_[p].triangularView<Eigen::Lower>().solveInPlace(y[p]);
    for (int s = column_start_[p]; s < column_start_[p + 1]; ++s) {
      y[static_cast<size_t>(rows_[static_cast<size_t>(s)])].noalias() -=
          lower_[static_cast<size_t>(s)] * y[p];
    }
  }
  x->resize(rhs.size());
  for (size_t p = n; p-- > 0;) {
    for (int s = column_start_[p]; s < column_start_[p + 1]; ++s) {
      y[p].noalias() -= lower_[static_cast<size_t>(s)].transpose() *
                        y[static_cast<size_t>(rows_[static_cast<size_t>(s)])];
    }
    factor_diagonal_[p].transpose().triangularView<Eigen::Upper>().solveInPlace(
        y[p]);
    x->segment<kBlockSize>(order_[p] * kBlockSize) = y[p];
  }
}

}  // namespace vggt_slam
