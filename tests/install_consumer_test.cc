// `cmake --install` gives a usable CMake package: install this build into a
// temporary prefix, configure and build tests/install_consumer (a program
// outside the project) against it with find_package(vggt_slam), run it. The
// installed vggt-slam finds its data files (the CLIP vocabulary) in the
// prefix.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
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

const std::string& Cmake() {
  static const std::string cmake = Quoted(VGGT_SLAM_CMAKE_COMMAND);
  return cmake;
}

// `cmake --install` of this build into `prefix`.
void Install(const fs::path& prefix) {
  RunOrFail(Cmake() + " --install " + Quoted(testing::BinaryDir()) +
            " --prefix " + Quoted(prefix));
}

TEST(InstallConsumerTest, FindPackageBuildsAndRunsAnExternalProgram) {
  const fs::path work = testing::MakeTempDir("install_consumer");
  const fs::path prefix = work / "prefix";
  Install(prefix);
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
  RunOrFail(Cmake() + " -S " +
            Quoted(testing::SourceDir() / "tests/install_consumer") + " -B " +
            Quoted(build) + " -DCMAKE_BUILD_TYPE=Release" +
            " -DCMAKE_PREFIX_PATH=" + Quoted(prefix));
  RunOrFail(Cmake() + " --build " + Quoted(build));
  const testing::CommandResult run = RunOrFail(Quoted(build / "consumer"));
  EXPECT_THAT(run.out, HasSubstr("count 4 median 2.5 max 4 util-median 2.5"));
  fs::remove_all(work);
}

// The installed programs read the CLIP vocabulary installed beside them
// (share/vggt-slam/clip), not the one in this source tree: a query through
// the installed vggt-slam works, then fails naming the installed copy once
// that copy is broken.
TEST(InstallConsumerTest, InstalledQueryReadsTheInstalledClipVocabulary) {
  const fs::path work = testing::MakeTempDir("install_query");
  const fs::path prefix = work / "prefix";
  Install(prefix);
  const fs::path vocab =
      prefix / "share/vggt-slam/clip/bpe_simple_vocab_16e6.txt.gz";
  ASSERT_TRUE(fs::exists(vocab));
  const std::string installed = fs::canonical(vocab).string();
  EXPECT_TRUE(fs::exists(prefix / "share/vggt-slam/clip/LICENSE"));

  const fs::path dataset = testing::SharedPath("data/sevenscenes_redkitchen");
  const fs::path images = work / "images";
  fs::create_directories(images);
  for (int frame = 0; frame <= 160; frame += 8) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", frame);
    fs::create_symlink(dataset / name, images / name);
  }
  const fs::path pe_core = testing::SourceDir() / "tests/fixtures/pe_core";
  const std::string model =
      " --semantic_model_path " +
      Quoted(pe_core / "pe_core_tiny.weights.safetensors") +
      " --semantic_model_config " +
      Quoted(testing::SourceDir() / "models/configs/pe-core-tiny-test.json");
  // env -u: the default path, not $VGGT_SLAM_CLIP_VOCAB.
  const std::string cli =
      "env -u VGGT_SLAM_CLIP_VOCAB " + Quoted(prefix / "bin/vggt-slam");
  const fs::path out = work / "out";
  RunOrFail(cli +
            " reconstruct --quiet --device cpu --predictor sim --sim_noise "
            "none --submap_size 4 --sim_dataset_path " +
            Quoted(dataset) + " --image_path " + Quoted(images) +
            " --output_path " + Quoted(out) + model);
  const std::string query = cli + " query --input_path " + Quoted(out) +
                            " --text 'a photo of a backpack' --print_tokens 1";
  // The ids of tests/fixtures/pe_core/tokens.json.
  EXPECT_THAT(RunOrFail(query).out,
              HasSubstr("tokens: 49406 320 1125 539 320 14894 49407 0 0"));

  fs::resize_file(vocab, 100);  // no longer a whole gzip file
  const testing::CommandResult broken = testing::RunCommand(query);
  EXPECT_EQ(broken.exit_code, 1);
  EXPECT_THAT(broken.err, HasSubstr(installed));
  fs::remove_all(work);
}

}  // namespace
}  // namespace vggt_slam
