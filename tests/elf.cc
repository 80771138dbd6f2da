#include "vggt_slam/testing/elf.h"

#include <sstream>
#include <stdexcept>

#include "vggt_slam/testing/testing.h"

namespace vggt_slam::testing {

std::vector<std::string> NeededLibraries(
    const std::filesystem::path& executable) {
  const CommandResult dynamic =
      RunCommand("readelf -d '" + executable.string() + "'");
  if (dynamic.exit_code != 0) {
    throw std::runtime_error("readelf -d " + executable.string() + ": " +
                             dynamic.err);
  }
  std::vector<std::string> needed;
  std::istringstream lines(dynamic.out);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.find("(NEEDED)") == std::string::npos) continue;
    const size_t begin = line.find('[');
    needed.push_back(line.substr(begin + 1, line.find(']') - begin - 1));
  }
  return needed;
}

}  // namespace vggt_slam::testing
