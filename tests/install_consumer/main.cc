// Prints the evo statistics of a few errors with the installed eval library.
#include <iostream>
#include <vector>

#include "vggt_slam/eval/metrics.h"
#include "vggt_slam/util/statistics.h"

int main() {
  const std::vector<double> errors = {3.0, 4.0, 1.0, 2.0};
  const vggt_slam::ErrorStatistics stats =
      vggt_slam::ComputeErrorStatistics(errors);
  std::cout << "count " << stats.count << " median " << stats.median << " max "
            << stats.max << " util-median " << vggt_slam::Median(errors)
            << "\n";
  return 0;
}
