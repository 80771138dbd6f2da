// The front end itself: the command table, the hand-over to vggt-slam-full,
// and that the fast executable stays free of the slow-loading libraries.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "vggt_slam/testing/elf.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string Quoted(const fs::path& path) { return "'" + path.string() + "'"; }

// The command names of `vggt-slam help`, without help and version.
std::vector<std::string> ListedCommands() {
  const testing::CommandResult help =
      testing::RunCommand(Quoted(testing::CliPath()) + " help");
  EXPECT_EQ(help.exit_code, 0) << help.err;
  std::istringstream lines(help.out.substr(help.out.find("Commands:")));
  std::vector<std::string> names;
  std::string line;
  std::getline(lines, line);
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string name;
    if (words >> name && name != "help" && name != "version")
      names.push_back(name);
  }
  return names;
}

TEST(VggtSlamTest, EveryListedCommandRunsItsHelp) {
  const std::vector<std::string> names = ListedCommands();
  ASSERT_GE(names.size(), 7u);
  for (const std::string& name : names) {
    const testing::CommandResult help =
        testing::RunCommand(Quoted(testing::CliPath()) + " " + name + " -h");
    EXPECT_EQ(help.exit_code, 0) << name << ": " << help.err;
    EXPECT_THAT(help.out, HasSubstr("vggt-slam " + name)) << name;
  }
}

TEST(VggtSlamTest, FastExecutableLoadsNoneOfTheSlowLibraries) {
  const std::vector<std::string> light =
      testing::NeededLibraries(testing::CliPath());
  ASSERT_FALSE(light.empty());
  for (const std::string& library : light) {
    for (const char* slow : {"torch",
                             "c10",
                             "OpenImageIO",
                             "ceres",
                             "opencv_imgcodecs",
                             "gdal",
                             "avcodec"}) {
      EXPECT_EQ(library.find(slow), std::string::npos)
          << "vggt-slam needs " << library;
    }
  }
  // The full executable is where they went.
  const std::vector<std::string> full = testing::NeededLibraries(
      testing::CliPath().parent_path() / "vggt-slam-full");
  EXPECT_THAT(full, ::testing::Contains(HasSubstr("torch")));
}

TEST(VggtSlamTest, MissingFullExecutableIsAOneLineError) {
  const fs::path dir = testing::MakeTempDir("front_alone");
  fs::copy_file(testing::CliPath(), dir / "vggt-slam");
  const testing::CommandResult run =
      testing::RunCommand(Quoted(dir / "vggt-slam") + " reconstruct -h");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr((dir / "vggt-slam-full").string()));
  EXPECT_EQ(run.err.find('\n'), run.err.size() - 1) << run.err;
  // Commands linked into the fast executable still work there.
  EXPECT_EQ(
      testing::RunCommand(Quoted(dir / "vggt-slam") + " evaluate -h").exit_code,
      0);
  fs::remove_all(dir);
}

TEST(VggtSlamTest, UnknownCommandIsAUsageError) {
  const testing::CommandResult run =
      testing::RunCommand(Quoted(testing::CliPath()) + " reconstrut");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("unknown command 'reconstrut'"));
}

}  // namespace
}  // namespace vggt_slam
