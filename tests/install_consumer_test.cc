// `cmake --install` gives a usable CMake package: install this build into a
// temporary prefix, configure and build tests/install_consumer (a program
// outside the project) against it with find_package(vggt_slam), run it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string Quoted(const fs::path& path) { return "'" + path.string() + "'"; }

testing::CommandResult RunOrFail(const std::string& command) {
  const testing::CommandResult result = testing::RunCommand(command);
  EXPECT_EQ(result.exit_code, 0) << command << "\n"
                                 << result.out << "\n"
                                 << result.err;
  return result;
}

TEST(InstallConsumerTest, FindPackageBuildsAndRunsAnExternalProgram) {
  const fs::path work = testing::MakeTempDir("install_consumer");
  const fs::path prefix = work / "prefix";
  const std::string cmake = Quoted(VGGT_SLAM_CMAKE_COMMAND);
  RunOrFail(cmake + " --install " + Quoted(testing::BinaryDir()) +
            " --prefix " + Quoted(prefix));
  ASSERT_TRUE(fs::exists(prefix / "include/vggt_slam/eval/metrics.h"));
  ASSERT_TRUE(fs::exists(prefix / "include/vggt_slam/nn/vggt.h"));
  // Test support is not part of the package.
  EXPECT_FALSE(fs::exists(prefix / "include/vggt_slam/testing"));
  bool found_config = false;
  for (const fs::directory_entry& entry :
       fs::recursive_directory_iterator(prefix)) {
    if (entry.path().filename() == "vggt_slamConfig.cmake") found_config = true;
  }
  EXPECT_TRUE(found_config);

  const fs::path build = work / "build";
  RunOrFail(cmake + " -S " +
            Quoted(testing::SourceDir() / "tests/install_consumer") + " -B " +
            Quoted(build) + " -DCMAKE_BUILD_TYPE=Release" +
            " -DCMAKE_PREFIX_PATH=" + Quoted(prefix));
  RunOrFail(cmake + " --build " + Quoted(build));
  const testing::CommandResult run = RunOrFail(Quoted(build / "consumer"));
  EXPECT_THAT(run.out, HasSubstr("count 4 median 2.5 max 4 util-median 2.5"));
  fs::remove_all(work);
}

}  // namespace
}  // namespace vggt_slam
