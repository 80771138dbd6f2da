#include "vggt_slam/pipeline/stages.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using testing::Contains;
using testing::InputErrorOf;

TEST(Stages, NamesRoundTripAndUnknownOnesAreRefused) {
  for (ReconstructStage stage : {ReconstructStage::kAll,
                                 ReconstructStage::kPlan,
                                 ReconstructStage::kPredict,
                                 ReconstructStage::kVerify,
                                 ReconstructStage::kFinish}) {
    EXPECT_EQ(ParseReconstructStage(ReconstructStageName(stage)), stage);
  }
  EXPECT_TRUE(Contains(InputErrorOf([] { ParseReconstructStage("train"); }),
                       "valid: all, plan, predict, verify, finish"));
}

TEST(Stages, ShardsPartitionTheSubmaps) {
  const Shard shard = ParseShard("2/3");
  EXPECT_EQ(shard.index, 2);
  EXPECT_EQ(shard.count, 3);
  EXPECT_EQ(shard.Name(), "2/3");
  // Every submap belongs to exactly one of the N shards.
  for (int k = 0; k < 20; ++k) {
    int owners = 0;
    for (int i = 0; i < 3; ++i) owners += Shard{i, 3}.Owns(k) ? 1 : 0;
    EXPECT_EQ(owners, 1) << k;
  }
  EXPECT_TRUE(shard.Owns(5));
  EXPECT_FALSE(shard.Owns(6));
  for (const char* bad : {"3/3", "-1/2", "1", "a/b", "1/0", "1/2/3", ""}) {
    EXPECT_TRUE(Contains(InputErrorOf([&] { ParseShard(bad); }), "--shard"))
        << bad;
  }
}

TEST(Stages, ShardIsOnlyForPredictAndVerify) {
  StageOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why)) << why;
  options.shard = {1, 4};
  EXPECT_FALSE(options.Check(&why));
  EXPECT_TRUE(Contains(why, "--stage predict or verify")) << why;
  options.stage = ReconstructStage::kVerify;
  EXPECT_TRUE(options.Check(&why)) << why;
}

TEST(Stages, OneShardCountPerStage) {
  const fs::path cache = testing::MakeTempDir("stages_claim");
  ClaimShardCount(cache, ReconstructStage::kPredict, {0, 4});
  // The same count again (a resubmitted task) and another stage are fine.
  ClaimShardCount(cache, ReconstructStage::kPredict, {3, 4});
  ClaimShardCount(cache, ReconstructStage::kVerify, {0, 2});
  const std::string error = InputErrorOf([&] {
    ClaimShardCount(cache, ReconstructStage::kPredict, {1, 2});
  });
  EXPECT_TRUE(Contains(error, "has 4 shards")) << error;
  EXPECT_TRUE(Contains(error, "use N = 4")) << error;
}

// A second task of a running shard waits for the first (whose note it
// reports) and gets the lock once the holder dies, however it dies.
TEST(Stages, ShardLockWaitsForItsHolderAndDiesWithIt) {
  const fs::path cache = testing::MakeTempDir("stages_lock");
  const Shard shard{1, 2};
  int ready[2];
  int release[2];
  ASSERT_EQ(pipe(ready), 0);
  ASSERT_EQ(pipe(release), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // Another task: takes the lock, says so, waits, then dies without
    // unlocking.
    const ShardLock lock(cache, ReconstructStage::kPredict, shard);
    if (write(ready[1], "y", 1) != 1) _exit(2);
    char ignored;
    if (read(release[0], &ignored, 1) != 1) _exit(3);
    _exit(0);
  }
  char ready_byte = 0;
  ASSERT_EQ(read(ready[0], &ready_byte, 1), 1);
  {
    // Another shard of the same stage is free at once.
    const ShardLock other(cache, ReconstructStage::kPredict, {0, 2});
    EXPECT_TRUE(other.waited_for().empty());
  }
  std::string busy;
  const ShardLock second(
      cache, ReconstructStage::kPredict, shard, [&](const std::string& note) {
        busy = note;
        // Let the holder die now; the constructor then gets the lock.
        EXPECT_EQ(write(release[1], "x", 1), 1);
      });
  EXPECT_TRUE(Contains(busy, "pid " + std::to_string(child))) << busy;
  EXPECT_EQ(second.waited_for(), busy);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_TRUE(
      Contains(ReadTextFile(second.path()), "pid " + std::to_string(getpid())));
}

}  // namespace
}  // namespace vggt_slam
