#include "vggt_slam/frontend/retrieval.h"

#include <algorithm>
#include <cmath>
#include <flann/flann.hpp>
#include <limits>
#include <tuple>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {

struct DescriptorDatabase::Index {
  std::unique_ptr<flann::Index<flann::L2<float>>> flann;
  bool approximate = false;
};

namespace {

flann::Matrix<float> AsFlann(const DescriptorMatrix& block) {
  return flann::Matrix<float>(const_cast<float*>(block.data()),
                              static_cast<size_t>(block.rows()),
                              static_cast<size_t>(block.cols()));
}

bool Better(const LoopCandidate& a, const LoopCandidate& b) {
  return std::tie(a.distance, a.query_frame, a.submap_index, a.frame_index) <
         std::tie(b.distance, b.query_frame, b.submap_index, b.frame_index);
}

}  // namespace

bool RetrievalOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(lc_threshold > 0 && std::isfinite(lc_threshold),
                         lc_threshold,
                         "a positive, finite L2 distance");
  VGGT_SLAM_CHECK_OPTION(max_loops >= 0, max_loops, ">= 0");
  VGGT_SLAM_CHECK_OPTION(
      exact_search_max_size >= 0, exact_search_max_size, ">= 0");
  VGGT_SLAM_CHECK_OPTION(approximate_trees >= 1, approximate_trees, ">= 1");
  VGGT_SLAM_CHECK_OPTION(approximate_checks >= 1, approximate_checks, ">= 1");
  return true;
}

DescriptorDatabase::DescriptorDatabase(int descriptor_dim,
                                       const RetrievalOptions& options)
    : descriptor_dim_(descriptor_dim),
      options_(options),
      index_(std::make_unique<Index>()) {
  if (descriptor_dim < 1) {
    VGGT_SLAM_THROW_INPUT("descriptor dimension must be >= 1, got "
                          << descriptor_dim);
  }
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("retrieval options: " << why);
}

DescriptorDatabase::~DescriptorDatabase() = default;

int DescriptorDatabase::size() const {
  return static_cast<int>(row_submap_.size());
}

bool DescriptorDatabase::approximate() const { return index_->approximate; }

void DescriptorDatabase::AddSubmap(int submap_index,
                                   const DescriptorMatrix& descriptors) {
  if (descriptors.cols() != descriptor_dim_) {
    VGGT_SLAM_THROW_INPUT("submap " << submap_index << ": descriptors have "
                                    << descriptors.cols()
                                    << " columns, the database holds "
                                    << descriptor_dim_ << "-d descriptors");
  }
  if (!descriptors.allFinite()) {
    VGGT_SLAM_THROW_INPUT("submap " << submap_index
                                    << ": descriptors are not all finite");
  }
  if (!block_submaps_.empty() && submap_index <= block_submaps_.back()) {
    VGGT_SLAM_THROW_INPUT("submap " << submap_index << " added after submap "
                                    << block_submaps_.back()
                                    << "; indices must increase");
  }
  if (descriptors.rows() == 0) return;
  blocks_.push_back(std::make_unique<DescriptorMatrix>(descriptors));
  block_submaps_.push_back(submap_index);
  for (int row = 0; row < descriptors.rows(); ++row) {
    row_submap_.push_back(submap_index);
    row_frame_.push_back(row);
  }

  const bool approximate = size() > options_.exact_search_max_size;
  if (index_->flann != nullptr && approximate == index_->approximate) {
    index_->flann->addPoints(AsFlann(*blocks_.back()));
    return;
  }
  // First block, or the database just outgrew exact search: index it all.
  const flann::IndexParams params =
      approximate ? flann::IndexParams(
                        flann::KDTreeIndexParams(options_.approximate_trees))
                  : flann::IndexParams(flann::LinearIndexParams());
  index_->flann = std::make_unique<flann::Index<flann::L2<float>>>(
      AsFlann(*blocks_.front()), params);
  index_->flann->buildIndex();
  for (size_t b = 1; b < blocks_.size(); ++b) {
    index_->flann->addPoints(AsFlann(*blocks_[b]));
  }
  index_->approximate = approximate;
}

std::vector<LoopCandidate> DescriptorDatabase::Nearest(
    const Eigen::Ref<const Eigen::RowVectorXf>& descriptor,
    int k,
    const std::vector<int>& excluded_submaps) const {
  if (descriptor.size() != descriptor_dim_) {
    VGGT_SLAM_THROW_INPUT("query descriptor has " << descriptor.size()
                                                  << " values, the database "
                                                     "holds "
                                                  << descriptor_dim_ << "-d");
  }
  if (k <= 0 || size() == 0) return {};
  const auto excluded = [&](int submap) {
    return std::find(excluded_submaps.begin(),
                     excluded_submaps.end(),
                     submap) != excluded_submaps.end();
  };
  // FLANN cannot filter, so ask for enough neighbours that k of them lie
  // outside the excluded submaps (exactly so for the linear index).
  size_t excluded_rows = 0;
  for (size_t b = 0; b < blocks_.size(); ++b) {
    if (excluded(block_submaps_[b])) excluded_rows += blocks_[b]->rows();
  }
  const size_t total = row_submap_.size();
  const size_t want = std::min(total, excluded_rows + static_cast<size_t>(k));

  const Eigen::RowVectorXf query = descriptor;
  flann::Matrix<float> query_matrix(
      const_cast<float*>(query.data()), 1, query.size());
  const flann::SearchParams search(options_.approximate_checks);
  std::vector<std::vector<size_t>> indices;
  std::vector<std::vector<float>> squared;
  index_->flann->knnSearch(query_matrix, indices, squared, want, search);
  // Rows tied with the k-th valid neighbour may lie beyond the window when
  // that neighbour is the last one returned; a radius search just past its
  // distance collects them all.
  if (squared[0].size() == want && want < total) {
    std::vector<float> valid;
    for (size_t i = 0; i < indices[0].size(); ++i) {
      const size_t id = indices[0][i];
      if (id < total && !excluded(row_submap_[id])) {
        valid.push_back(squared[0][i]);
      }
    }
    if (valid.size() < static_cast<size_t>(k) ||
        valid[k - 1] == squared[0].back()) {
      const float radius =
          std::nextafter(squared[0].back(), std::numeric_limits<float>::max());
      index_->flann->radiusSearch(
          query_matrix, indices, squared, radius, search);
    }
  }

  std::vector<LoopCandidate> found;
  for (size_t id : indices[0]) {
    if (id >= total || excluded(row_submap_[id])) continue;
    LoopCandidate candidate;
    candidate.query_frame = 0;
    candidate.submap_index = row_submap_[id];
    candidate.frame_index = row_frame_[id];
    // The reported distance is recomputed in double from the stored row.
    size_t block = 0;
    while (block_submaps_[block] != candidate.submap_index) ++block;
    candidate.distance =
        (blocks_[block]->row(candidate.frame_index).cast<double>() -
         query.cast<double>())
            .norm();
    found.push_back(candidate);
  }
  std::sort(found.begin(), found.end(), Better);
  if (found.size() > static_cast<size_t>(k)) found.resize(k);
  return found;
}

std::vector<LoopCandidate> DescriptorDatabase::FindLoopCandidates(
    int query_submap_index, const DescriptorMatrix& descriptors) const {
  if (descriptors.cols() != descriptor_dim_) {
    VGGT_SLAM_THROW_INPUT("query submap "
                          << query_submap_index << ": descriptors have "
                          << descriptors.cols() << " columns, the database "
                          << "holds " << descriptor_dim_ << "-d descriptors");
  }
  std::vector<int> excluded = {query_submap_index};
  // The immediately previous regular submap overlaps the query by a frame
  // and always looks alike; it is not a loop.
  for (size_t b = block_submaps_.size(); b-- > 0;) {
    if (block_submaps_[b] < query_submap_index) {
      excluded.push_back(block_submaps_[b]);
      break;
    }
  }
  std::vector<LoopCandidate> candidates;
  for (int row = 0; row < descriptors.rows(); ++row) {
    const std::vector<LoopCandidate> nearest =
        Nearest(descriptors.row(row), 1, excluded);
    if (!nearest.empty() && nearest[0].distance < options_.lc_threshold) {
      candidates.push_back(nearest[0]);
      candidates.back().query_frame = row;
    }
  }
  std::sort(candidates.begin(), candidates.end(), Better);
  if (candidates.size() > static_cast<size_t>(options_.max_loops)) {
    candidates.resize(options_.max_loops);
  }
  return candidates;
}

}  // namespace vggt_slam
