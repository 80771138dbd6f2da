// The layering of docs/architecture.md as the dynamic linker sees it: the
// test executables of the torch-free modules (frontend_types, backend, sim,
// eval) and the back-end benchmark need neither libtorch nor c10, nor
// OpenImageIO. CMake writes the list of executables to check
// (torch_free_binaries.txt beside this test), one path per line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "vggt_slam/testing/elf.h"

namespace vggt_slam {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> TorchFreeBinaries() {
  std::ifstream in(VGGT_SLAM_TORCH_FREE_BINARIES);
  EXPECT_TRUE(in) << VGGT_SLAM_TORCH_FREE_BINARIES;
  std::vector<fs::path> paths;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty()) paths.emplace_back(line);
  }
  return paths;
}

TEST(LayeringTest, TorchFreeModulesLinkNeitherLibtorchNorC10) {
  const std::vector<fs::path> binaries = TorchFreeBinaries();
  ASSERT_GE(binaries.size(), 10u);
  for (const fs::path& binary : binaries) {
    ASSERT_TRUE(fs::exists(binary)) << binary;
    const std::vector<std::string> needed = testing::NeededLibraries(binary);
    ASSERT_FALSE(needed.empty()) << binary;
    for (const std::string& library : needed) {
      for (const char* heavy : {"torch", "c10", "OpenImageIO"}) {
        EXPECT_EQ(library.find(heavy), std::string::npos)
            << binary.filename().string() << " needs " << library;
      }
    }
  }
}

}  // namespace
}  // namespace vggt_slam
