// Timestamp association between a ground-truth and an estimated trajectory,
// reproducing the two tools people compare against.
#pragma once

#include <cstddef>
#include <vector>

namespace vggt_slam {

// Pairs of pose indices; pair k is (groundtruth_indices[k],
// estimate_indices[k]).
struct Association {
  std::vector<size_t> groundtruth_indices;
  std::vector<size_t> estimate_indices;

  size_t size() const { return groundtruth_indices.size(); }
};

// evo's rule (evo.core.sync.associate_trajectories): the trajectory with fewer
// poses drives (the estimate when both are equally long); for each of its
// stamps the nearest stamp of the other one is taken (the first on ties) and
// the pair kept when |dt| <= max_time_diff_s. Not one-to-one: a pose of the
// longer trajectory can be used twice. `time_offset_s` is added to the
// estimate's stamps. Pairs come in the order of the driving trajectory.
// Stamps must be sorted increasingly.
Association AssociateLikeEvo(const std::vector<double>& groundtruth_stamps_s,
                             const std::vector<double>& estimate_stamps_s,
                             double max_time_diff_s,
                             double time_offset_s);

// TUM RGB-D's associate.py (used by evaluate_ate.py): every pair with
// |t_gt - (t_est + time_offset_s)| < max_time_diff_s (strict) is a candidate;
// candidates are taken greedily by increasing |dt| (ties by ground-truth then
// estimate stamp), each pose at most once. Pairs are sorted by ground-truth
// stamp. Stamps must be sorted increasingly.
Association AssociateLikeTum(const std::vector<double>& groundtruth_stamps_s,
                             const std::vector<double>& estimate_stamps_s,
                             double max_time_diff_s,
                             double time_offset_s);

}  // namespace vggt_slam
