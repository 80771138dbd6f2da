// Order statistics with numpy's definitions, the one home for medians and
// percentiles in the project (the reference implementation computes them
// with numpy, so ours must agree to the last bit where it can).
#pragma once

#include <vector>

namespace vggt_slam {

// numpy.median: the middle value of the sorted values, or the mean of the two
// middle values when their count is even. Throws InternalError when `values`
// is empty.
double Median(std::vector<double> values);

// numpy.percentile(values, percent) with its default "linear" method: the
// order statistics around position percent / 100 * (n - 1), linearly
// interpolated. Reorders `values` (no copy: confidence maps are large).
// Throws InternalError when `values` is empty or percent is outside
// [0, 100].
double PercentileInPlace(std::vector<float>* values, double percent);
double PercentileInPlace(std::vector<double>* values, double percent);

// The mean of the values >= numpy.percentile(values, percent): every value
// tied at the cut is kept, so more than (100 - percent) % can enter the mean
// (the released match score's rule). Throws InternalError as above.
double MeanAtOrAbovePercentile(const std::vector<double>& values,
                               double percent);

}  // namespace vggt_slam
