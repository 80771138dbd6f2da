// Loop-closure retrieval (METHOD.md §5): a database of global image
// descriptors (SALAD, 8448-d, L2-normalised) of the keyframes of regular
// submaps, searched with FLANN under the L2 distance.
//
// Search is exact (a linear scan) up to RetrievalOptions::
// exact_search_max_size stored descriptors and approximate (FLANN's
// randomized kd-trees) above; benchmarks/retrieval_benchmark.cc measures
// both, which is where the default comes from.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace vggt_slam {

// One descriptor per row.
using DescriptorMatrix =
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct RetrievalOptions {
  // A stored keyframe is a loop candidate when its descriptor's L2 distance
  // to the query is below this (METHOD.md §5 lc_threshold).
  double lc_threshold = 0.95;
  // Loop candidates kept per query submap, best first (METHOD.md §5).
  int max_loops = 1;
  // Exact search up to this many stored descriptors, approximate above.
  // Measured per 8448-d query (retrieval_benchmark, CPU time, this 2-core
  // machine under load): the exact scan is memory-bound at ~5.8 ms per 1k
  // stored (58 ms at 10k, 912 ms at 100k); 8 kd-trees with 2048 checks take
  // 11-32 ms from 1k to 100k with recall 1.0. The two cost the same near
  // 3-5k, so up to 5000 (hundreds of submaps) the answer stays exact.
  int exact_search_max_size = 5000;
  // Randomized kd-trees of the approximate index.
  int approximate_trees = 8;
  // Leaves visited per approximate query: 512 was 5x faster at 100k but
  // found the exact nearest for only 30 of 32 queries; 2048 found all.
  int approximate_checks = 2048;

  bool Check(std::string* why) const;
};

// A stored keyframe retrieved for one frame of a query submap.
struct LoopCandidate {
  int query_frame = -1;   // row of the query descriptor matrix
  int submap_index = -1;  // regular submap the keyframe belongs to
  int frame_index = -1;   // its row in that submap's descriptor matrix
  double distance = 0;    // L2 distance between the two descriptors
};

class DescriptorDatabase {
 public:
  // Throws InputError when `descriptor_dim` < 1 or `options` fail Check.
  explicit DescriptorDatabase(int descriptor_dim,
                              const RetrievalOptions& options = {});
  ~DescriptorDatabase();
  DescriptorDatabase(const DescriptorDatabase&) = delete;
  DescriptorDatabase& operator=(const DescriptorDatabase&) = delete;

  // Stores the descriptors of regular submap `submap_index`, one row per
  // frame (row i is frame i). Indices must increase from call to call;
  // loop-closure submaps are never added. Throws InputError on a wrong
  // column count, a non-finite value or a non-increasing index.
  void AddSubmap(int submap_index, const DescriptorMatrix& descriptors);

  // The retrieval rule of METHOD.md §5 for a new submap: for each row of
  // `descriptors`, the nearest stored keyframe outside submap
  // `query_submap_index` and outside the most recent stored submap before
  // it; those with distance < lc_threshold; the best max_loops of them by
  // distance. Ties go to the lower query frame, then the earlier stored
  // keyframe (lower submap index, then frame index).
  std::vector<LoopCandidate> FindLoopCandidates(
      int query_submap_index, const DescriptorMatrix& descriptors) const;

  // Up to `k` nearest stored keyframes to `descriptor` (a row vector),
  // skipping the submaps in `excluded_submaps`, nearest first with the same
  // tie rule; query_frame is 0.
  std::vector<LoopCandidate> Nearest(
      const Eigen::Ref<const Eigen::RowVectorXf>& descriptor,
      int k,
      const std::vector<int>& excluded_submaps) const;

  int descriptor_dim() const { return descriptor_dim_; }
  // Number of stored descriptors.
  int size() const;
  // Whether queries currently use the approximate index.
  bool approximate() const;

 private:
  struct Index;
  int descriptor_dim_;
  RetrievalOptions options_;
  // One block per submap; FLANN keeps pointers into these, so blocks never
  // move once added.
  std::vector<std::unique_ptr<DescriptorMatrix>> blocks_;
  std::vector<int> block_submaps_;
  std::vector<int> row_submap_;  // per stored row: submap index
  std::vector<int> row_frame_;   // per stored row: frame index
  std::unique_ptr<Index> index_;
};

}  // namespace vggt_slam
