// Order statistics shared by the modules (one home for numpy's percentile).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace vggt_slam {

// numpy.percentile(values, percent) with its default "linear" method: the
// order statistics around position percent / 100 * (n - 1), linearly
// interpolated, computed in double. Tied values are ordinary order
// statistics (a run of equal values interpolates to that value). Takes the
// values by copy (they are partially reordered). The caller checks that
// `values` is not empty and that percent is in [0, 100].
template <typename T>
double NumpyPercentile(std::vector<T> values, double percent) {
  const double position =
      percent / 100.0 * static_cast<double>(values.size() - 1);
  const size_t lower = static_cast<size_t>(std::floor(position));
  const double fraction = position - static_cast<double>(lower);
  std::nth_element(values.begin(), values.begin() + lower, values.end());
  const double lower_value = values[lower];
  if (lower + 1 >= values.size() || fraction <= 0.0) return lower_value;
  const double upper_value =
      *std::min_element(values.begin() + lower + 1, values.end());
  return lower_value + fraction * (upper_value - lower_value);
}

// Mean of the values >= NumpyPercentile(values, percent): every value tied
// at the cut is kept, so more than (100 - percent) % can enter the mean. The
// caller checks that `values` is not empty and percent is in [0, 100].
inline double MeanAtOrAbovePercentile(const std::vector<double>& values,
                                      double percent) {
  const double cut = NumpyPercentile(values, percent);
  double sum = 0.0;
  int count = 0;
  for (double value : values) {
    if (value >= cut) {
      sum += value;
      ++count;
    }
  }
  return sum / count;
}

}  // namespace vggt_slam
