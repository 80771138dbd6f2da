// What the dynamic linker will load for an executable, for the tests that
// guard the layering (tests/layering_test.cc) and the fast CLI start-up
// (tools/vggt_slam_test.cc). Part of vggt_slam::testing.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace vggt_slam::testing {

// The NEEDED entries of `executable`'s dynamic section (`readelf -d`), e.g.
// "libc.so.6", in file order. Throws std::runtime_error when readelf fails.
std::vector<std::string> NeededLibraries(
    const std::filesystem::path& executable);

}  // namespace vggt_slam::testing
