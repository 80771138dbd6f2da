#include "vggt_slam/eval/association.h"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace vggt_slam {
namespace {

// `stamps` + `offset` element by element, rounded exactly as evo and TUM do
// (the offset is added to each stamp before any difference is taken).
std::vector<double> Shifted(const std::vector<double>& stamps, double offset) {
  std::vector<double> shifted(stamps.size());
  std::transform(
      stamps.begin(), stamps.end(), shifted.begin(), [offset](double t) {
        return t + offset;
      });
  return shifted;
}

// Index of the first minimum of |sorted[j] - stamp| (numpy's argmin). The
// differences fall then rise along a sorted list, so the minimum sits at the
// crossing; equal neighbours can only appear to its left.
size_t NearestIndex(const std::vector<double>& sorted, double stamp) {
  const size_t upper = static_cast<size_t>(
      std::lower_bound(sorted.begin(), sorted.end(), stamp) - sorted.begin());
  const auto diff = [&](size_t j) { return std::abs(sorted[j] - stamp); };
  size_t best = upper;
  if (upper == sorted.size() || (upper > 0 && diff(upper - 1) <= diff(upper))) {
    best = upper - 1;
  }
  while (best > 0 && diff(best - 1) == diff(best)) --best;
  return best;
}

}  // namespace

Association AssociateLikeEvo(const std::vector<double>& groundtruth_stamps_s,
                             const std::vector<double>& estimate_stamps_s,
                             double max_time_diff_s,
                             double time_offset_s) {
  Association association;
  if (groundtruth_stamps_s.empty() || estimate_stamps_s.empty()) {
    return association;
  }
  // evo shifts the longer list: by +offset when it is the estimate, by
  // -offset when it is the ground truth; the shorter list is used as read.
  const bool estimate_longer =
      estimate_stamps_s.size() > groundtruth_stamps_s.size();
  const std::vector<double>& driving =
      estimate_longer ? groundtruth_stamps_s : estimate_stamps_s;
  const std::vector<double> searched =
      estimate_longer ? Shifted(estimate_stamps_s, time_offset_s)
                      : Shifted(groundtruth_stamps_s, -time_offset_s);
  std::vector<size_t>& driving_indices = estimate_longer
                                             ? association.groundtruth_indices
                                             : association.estimate_indices;
  std::vector<size_t>& searched_indices = estimate_longer
                                              ? association.estimate_indices
                                              : association.groundtruth_indices;
  for (size_t i = 0; i < driving.size(); ++i) {
    const size_t j = NearestIndex(searched, driving[i]);
    if (std::abs(searched[j] - driving[i]) <= max_time_diff_s) {
      driving_indices.push_back(i);
      searched_indices.push_back(j);
    }
  }
  return association;
}

Association AssociateLikeTum(const std::vector<double>& groundtruth_stamps_s,
                             const std::vector<double>& estimate_stamps_s,
                             double max_time_diff_s,
                             double time_offset_s) {
  const std::vector<double> shifted = Shifted(estimate_stamps_s, time_offset_s);
  // (|dt|, gt index, est index): with strictly increasing stamps, index order
  // is stamp order, so sorting these tuples is associate.py's sort.
  std::vector<std::tuple<double, size_t, size_t>> candidates;
  for (size_t i = 0; i < groundtruth_stamps_s.size(); ++i) {
    const double t = groundtruth_stamps_s[i];
    // A generous window from the sorted list; the exact test decides.
    auto j = std::lower_bound(
        shifted.begin(), shifted.end(), t - 2.0 * max_time_diff_s);
    for (; j != shifted.end() && *j <= t + 2.0 * max_time_diff_s; ++j) {
      const double diff = std::abs(t - *j);
      if (diff < max_time_diff_s) {
        candidates.emplace_back(
            diff, i, static_cast<size_t>(j - shifted.begin()));
      }
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<bool> groundtruth_used(groundtruth_stamps_s.size(), false);
  std::vector<bool> estimate_used(estimate_stamps_s.size(), false);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const auto& [diff, i, j] : candidates) {
    if (groundtruth_used[i] || estimate_used[j]) continue;
    groundtruth_used[i] = true;
    estimate_used[j] = true;
    matches.emplace_back(i, j);
  }
  std::sort(matches.begin(), matches.end());
  Association association;
  for (const auto& [i, j] : matches) {
    association.groundtruth_indices.push_back(i);
    association.estimate_indices.push_back(j);
  }
  return association;
}

}  // namespace vggt_slam
