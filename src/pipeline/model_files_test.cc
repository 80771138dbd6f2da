#include "vggt_slam/pipeline/model_files.h"

#include <gtest/gtest.h>

#include <string>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

fs::path WriteFile(const fs::path& path, const std::string& bytes) {
  WriteFileAtomically(
      path, [&](std::ostream& out) { out << bytes; }, true);
  return path;
}

TEST(Sha256OfFileTest, MatchesTheFipsTestVectors) {
  const fs::path dir = testing::MakeTempDir("sha256");
  // FIPS 180-2, appendix B.1 and the empty message.
  EXPECT_EQ(Sha256OfFile(WriteFile(dir / "abc", "abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256OfFile(WriteFile(dir / "empty", "")),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  // One million 'a' (FIPS 180-2 B.3).
  EXPECT_EQ(Sha256OfFile(WriteFile(dir / "million", std::string(1000000, 'a'))),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_THROW(Sha256OfFile(dir / "missing"), InputError);
}

TEST(ModelFilesTest, DescribeRecordsSizeAndDigest) {
  const fs::path path =
      WriteFile(testing::MakeTempDir("model_files") / "w.bin", "abc");
  const ModelFile file = DescribeModelFile("vggt_weights", path);
  EXPECT_EQ(file.role, "vggt_weights");
  EXPECT_EQ(file.path, path);
  EXPECT_EQ(file.bytes, 3u);
  EXPECT_EQ(file.sha256.substr(0, 8), "ba7816bf");
}

TEST(ModelFilesTest, CheckRefusesOtherContentOrAMissingRole) {
  const fs::path dir = testing::MakeTempDir("model_files_check");
  const ModelFile a =
      DescribeModelFile("vggt_weights", WriteFile(dir / "a", "a"));
  const ModelFile b =
      DescribeModelFile("vggt_weights", WriteFile(dir / "b", "b"));
  const ModelFile salad =
      DescribeModelFile("salad_weights", WriteFile(dir / "s", "s"));
  EXPECT_NO_THROW(CheckSameModelFiles({a, salad}, {a}, "OUT/report.json"));
  try {
    CheckSameModelFiles({b}, {a}, "OUT/report.json");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find("OUT/report.json: the vggt_weights file"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find(a.sha256), std::string::npos);
    EXPECT_NE(what.find(b.sha256), std::string::npos);
  }
  EXPECT_THROW(CheckSameModelFiles({a}, {a, salad}, "OUT/report.json"),
               InputError);
}

}  // namespace
}  // namespace vggt_slam
