#include "vggt_slam/util/file.h"

#include <gtest/gtest.h>

#include <fstream>
#include <stdexcept>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

TEST(WriteFileAtomically, WritesAndLeavesNoTemporary) {
  const fs::path dir = testing::MakeTempDir("atomic");
  const fs::path path = dir / "out.txt";
  WriteFileAtomically(path, [](std::ostream& out) { out << "hello\n"; });
  EXPECT_EQ(ReadLines(path), std::vector<std::string>{"hello"});
  EXPECT_EQ(
      std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(WriteFileAtomically, FailureKeepsThePreviousFile) {
  const fs::path dir = testing::MakeTempDir("atomic_fail");
  const fs::path path = dir / "out.txt";
  WriteFileAtomically(path, [](std::ostream& out) { out << "old\n"; });
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](std::ostream& out) {
                                     out << "partial";
                                     throw std::runtime_error("crash");
                                   }),
               std::runtime_error);
  EXPECT_EQ(ReadLines(path), std::vector<std::string>{"old"});
  EXPECT_EQ(
      std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(WriteFileAtomically, MissingFolderIsAnInputError) {
  try {
    WriteFileAtomically("/nonexistent_dir_xyz/out.txt",
                        [](std::ostream& out) { out << "x"; });
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("/nonexistent_dir_xyz/out.txt"),
              std::string::npos);
  }
}

TEST(ReadTextFile, KeepsBytesAndNewlinesExactly) {
  const fs::path path = testing::MakeTempDir("read_text") / "a.json";
  const std::string text = "{\"a\": 1}\r\n\n\xc3\xa9";
  WriteFileAtomically(
      path, [&](std::ostream& out) { out << text; }, true);
  EXPECT_EQ(ReadTextFile(path), text);
  EXPECT_EQ(FileSizeOrZero(path), text.size());
  EXPECT_THROW(ReadTextFile(path.parent_path() / "missing.json"), InputError);
  EXPECT_EQ(FileSizeOrZero(path.parent_path() / "missing.json"), 0u);
}

TEST(RequireFile, NamesTheMissingFile) {
  try {
    RequireFile("/no/such/file.txt", "trajectory");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "trajectory /no/such/file.txt does not exist");
  }
}

TEST(Check, ThrowsInternalErrorWithLocation) {
  try {
    VGGT_SLAM_CHECK(1 + 1 == 3, "value " << 2);
    FAIL() << "expected InternalError";
  } catch (const InternalError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("file_test.cc"), std::string::npos);
    EXPECT_NE(message.find("value 2"), std::string::npos);
  }
}

}  // namespace
}  // namespace vggt_slam
