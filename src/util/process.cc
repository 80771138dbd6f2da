#include "vggt_slam/util/process.h"

#include <fstream>
#include <string>
#include <vector>

#include "vggt_slam/util/string.h"

namespace vggt_slam {

size_t PeakRssBytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (!StartsWith(line, "VmHWM:")) continue;
    const std::vector<std::string_view> fields = SplitFields(line);
    if (fields.size() >= 2) {
      if (const auto kb = ParseInt(fields[1])) {
        return static_cast<size_t>(*kb) * 1024;
      }
    }
  }
  return 0;
}

}  // namespace vggt_slam
