#include "vggt_slam/util/statistics.h"

#include <algorithm>
#include <cmath>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

template <typename T>
double Percentile(std::vector<T>* values, double percent) {
  VGGT_SLAM_CHECK(!values->empty(), "percentile of nothing");
  VGGT_SLAM_CHECK(percent >= 0.0 && percent <= 100.0,
                  "percentile " << percent << " outside [0, 100]");
  const double position =
      percent / 100.0 * static_cast<double>(values->size() - 1);
  const size_t lower = static_cast<size_t>(std::floor(position));
  const double fraction = position - static_cast<double>(lower);
  // nth_element then the minimum of the upper part: O(n), no full sort.
  std::nth_element(values->begin(), values->begin() + lower, values->end());
  const double lower_value = (*values)[lower];
  if (lower + 1 >= values->size() || !(fraction > 0.0)) return lower_value;
  const double upper_value =
      *std::min_element(values->begin() + lower + 1, values->end());
  return lower_value + fraction * (upper_value - lower_value);
}

}  // namespace

double Median(std::vector<double> values) {
  VGGT_SLAM_CHECK(!values.empty(), "median of nothing");
  const size_t n = values.size();
  const size_t middle = n / 2;
  std::nth_element(values.begin(), values.begin() + middle, values.end());
  const double upper = values[middle];
  if (n % 2 == 1) return upper;
  // numpy averages the two middle values (mean of a 2-element slice).
  const double lower =
      *std::max_element(values.begin(), values.begin() + middle);
  return 0.5 * (lower + upper);
}

double PercentileInPlace(std::vector<float>* values, double percent) {
  return Percentile(values, percent);
}

double PercentileInPlace(std::vector<double>* values, double percent) {
  return Percentile(values, percent);
}

double MeanAtOrAbovePercentile(const std::vector<double>& values,
                               double percent) {
  std::vector<double> reordered = values;
  const double cut = Percentile(&reordered, percent);
  double sum = 0.0;
  size_t count = 0;
  for (const double value : values) {
    if (value >= cut) {
      sum += value;
      ++count;
    }
  }
  return sum / static_cast<double>(count);
}

}  // namespace vggt_slam
