// Facts about this process for reports.
#pragma once

#include <cstddef>

namespace vggt_slam {

// The peak resident set size so far (VmHWM of /proc/self/status), bytes;
// 0 where the kernel does not report it.
size_t PeakRssBytes();

}  // namespace vggt_slam
