#include "vggt_slam/pipeline/batch.h"

#include <gtest/gtest.h>

#include <fstream>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using testing::Contains;
using testing::InputErrorOf;

fs::path WriteManifest(const fs::path& dir, const std::string& text) {
  const fs::path path = dir / "sets.tsv";
  std::ofstream(path) << text;
  return path;
}

TEST(Batch, ManifestLinesBecomeSetsWithTheirFlags) {
  const fs::path dir = testing::MakeTempDir("batch_manifest");
  const fs::path manifest = WriteManifest(
      dir,
      "# image folder\toutput folder\tflags\n"
      "\n"
      "scans/a\tout/a\n"
      "/data/b\t/results/b\t--submap_size 8 --predictor sim\t--quiet\n");
  const std::vector<BatchSet> sets = ReadBatchManifest(manifest);
  ASSERT_EQ(sets.size(), 2u);
  EXPECT_EQ(sets[0].image_path, dir / "scans/a");
  EXPECT_EQ(sets[0].output_path, dir / "out/a");
  EXPECT_TRUE(sets[0].flags.empty());
  EXPECT_EQ(sets[0].line, 3);
  EXPECT_EQ(sets[1].image_path, "/data/b");
  EXPECT_EQ(sets[1].flags,
            (std::vector<std::string>{
                "--submap_size", "8", "--predictor", "sim", "--quiet"}));
}

TEST(Batch, BadManifestsAreRefusedNamingTheLine) {
  const fs::path dir = testing::MakeTempDir("batch_manifest_bad");
  const auto error_of = [&](const std::string& text) {
    return InputErrorOf([&] { ReadBatchManifest(WriteManifest(dir, text)); });
  };
  EXPECT_TRUE(Contains(error_of("a\n"), "sets.tsv:1: expected IMAGE_FOLDER"));
  EXPECT_TRUE(Contains(error_of("a\tb\t--stage plan\n"),
                       "sets.tsv:1: --stage is not a manifest flag"));
  EXPECT_TRUE(Contains(error_of("a\tb\t--resume=1\n"),
                       "--resume=1 is not a manifest flag"));
  EXPECT_TRUE(
      Contains(error_of("a\tout\nc\t./out\n"), "sets.tsv:2: output folder"));
  EXPECT_TRUE(Contains(error_of("# nothing\n"), "no sets"));
}

TEST(Batch, ResourcesThatWouldBreakAnSbatchLineAreRefused) {
  BatchOptions options;
  options.manifest_path = "sets.tsv";
  options.work_path = "/tmp/work";
  std::string why;
  EXPECT_TRUE(options.Check(&why)) << why;
  options.gres = "gpu:1 --wrap=x";
  EXPECT_FALSE(options.Check(&why));
  EXPECT_TRUE(Contains(why, "--gres")) << why;
  options.gres = "gpu:1";
  options.time = "01:00:00\nrm";
  EXPECT_FALSE(options.Check(&why));
  options.time = "";
  options.work_path = "/tmp/my work";
  EXPECT_FALSE(options.Check(&why));
  EXPECT_TRUE(Contains(why, "--work_path")) << why;
}

TEST(Batch, TasksOfASetResumeAndFollowTheStages) {
  BatchSet set;
  set.image_path = "/in";
  set.output_path = "/out";
  set.flags = {"--predictor", "sim"};
  BatchOptions options;
  options.work_path = "/work";
  options.num_shards = 3;
  const std::vector<BatchTask> tasks = StageTasks(set, 7, options);
  ASSERT_EQ(tasks.size(), 8u);  // plan, 3 predict, 3 verify, finish
  EXPECT_EQ(tasks[0].stage, "plan");
  EXPECT_EQ(tasks[2].stage, "predict");
  EXPECT_EQ(tasks[2].shard, 1);
  EXPECT_EQ(tasks[2].log, "/work/set_007/logs/predict_1.log");
  EXPECT_EQ(tasks[7].stage, "finish");
  const std::vector<std::string> expected = {"reconstruct",
                                             "--image_path",
                                             "/in",
                                             "--output_path",
                                             "/out",
                                             "--predictor",
                                             "sim",
                                             "--resume",
                                             "1",
                                             "--stage",
                                             "verify",
                                             "--shard",
                                             "2/3"};
  EXPECT_EQ(tasks[6].arguments, expected);
}

TEST(Batch, DryRunWritesOneScriptPerStageWithArraysAndResources) {
  const fs::path dir = testing::MakeTempDir("batch_dry_run");
  BatchSet set;
  set.image_path = dir / "in it's";  // a quote survives the shell
  set.output_path = dir / "out";
  BatchOptions options;
  options.work_path = dir / "work";
  options.executable = "/opt/bin/vggt-slam";
  options.num_shards = 4;
  options.dry_run = true;
  options.partition = "gpu";
  options.gres = "gpu:1";
  options.time = "01:00:00";
  options.mem = "32G";
  options.cpus_per_task = 8;
  const std::vector<SlurmSet> sets = SubmitToSlurm({set}, options);
  ASSERT_EQ(sets.size(), 1u);
  EXPECT_TRUE(sets[0].job_ids.empty());
  ASSERT_EQ(sets[0].scripts.size(), 4u);
  EXPECT_EQ(sets[0].stages,
            (std::vector<std::string>{"plan", "predict", "verify", "finish"}));
  const std::string plan = ReadTextFile(sets[0].scripts[0]);
  const std::string predict = ReadTextFile(sets[0].scripts[1]);
  EXPECT_EQ(sets[0].scripts[1], dir / "work/set_000/predict.sbatch");
  EXPECT_TRUE(Contains(predict, "#SBATCH --array=0-3\n"));
  EXPECT_TRUE(Contains(predict, "#SBATCH --gres=gpu:1\n"));
  EXPECT_TRUE(Contains(predict, "#SBATCH --partition=gpu\n"));
  EXPECT_TRUE(Contains(predict, "#SBATCH --time=01:00:00\n"));
  EXPECT_TRUE(Contains(predict, "#SBATCH --mem=32G\n"));
  EXPECT_TRUE(Contains(predict, "#SBATCH --cpus-per-task=8\n"));
  EXPECT_TRUE(
      Contains(predict,
               "#SBATCH --output=" +
                   (dir / "work/set_000/logs/predict_%a.log").string()));
  EXPECT_TRUE(Contains(predict, "exec '/opt/bin/vggt-slam' 'reconstruct'"));
  EXPECT_TRUE(Contains(predict, "/in it'\\''s' '--output_path'"));
  EXPECT_TRUE(Contains(predict,
                       "'--resume' '1' '--stage' 'predict' --shard "
                       "\"${SLURM_ARRAY_TASK_ID}/4\"\n"));
  // Plan and finish are single tasks, with the same resources (they resolve
  // the networks to check the fingerprint).
  EXPECT_TRUE(Contains(plan, "#SBATCH --gres=gpu:1\n"));
  EXPECT_FALSE(Contains(plan, "--array"));
  EXPECT_TRUE(Contains(plan, "'--stage' 'plan'\n"));
  EXPECT_TRUE(Contains(ReadTextFile(sets[0].scripts[3]), "'--stage' 'finish'"));
  EXPECT_TRUE((fs::status(sets[0].scripts[2]).permissions() &
               fs::perms::owner_exec) != fs::perms::none);
}

// The local engine with a stand-in executable that logs its arguments:
// every task runs once, after every task of the stage before it; a failure
// stops its own set only.
TEST(Batch, LocalEngineRunsStagesInOrderAndIsolatesFailures) {
  const fs::path dir = testing::MakeTempDir("batch_local");
  const fs::path journal = dir / "journal.txt";
  const fs::path fake = dir / "fake-vggt-slam";
  std::ofstream(fake) << "#!/bin/sh\n"
                         "out=$5; stage=$9; shard=${11:-}\n"
                         "echo \"$out $stage $shard\" >> '"
                      << journal.string()
                      << "'\n"
                         "case \"$out\" in *bad*) [ \"$stage\" = predict ] && "
                         "[ \"$shard\" = 1/2 ] && exit 3;; esac\n"
                         "exit 0\n";
  fs::permissions(fake, fs::perms::owner_all);
  BatchSet good;
  good.image_path = dir / "in";
  good.output_path = dir / "good";
  BatchSet bad = good;
  bad.output_path = dir / "bad";
  BatchOptions options;
  options.work_path = dir / "work";
  options.executable = fake;
  options.num_shards = 2;
  options.num_workers = 3;
  const LocalBatchResult result = RunLocalBatch({good, bad}, options);
  EXPECT_EQ(result.num_tasks, 12);
  EXPECT_EQ(result.num_failed, 1);
  EXPECT_EQ(result.num_skipped, 3);  // bad: verify 0, verify 1, finish
  ASSERT_EQ(result.failures.size(), 1u);
  EXPECT_TRUE(Contains(result.failures[0], "predict 1/2 failed (exit 3), see"));
  const std::vector<std::string> lines = ReadLines(journal);
  std::map<std::string, std::vector<std::string>> by_set;
  for (const std::string& line : lines) {
    const std::vector<std::string> words = Split(line, ' ');
    by_set[words[0]].push_back(words[1] + (words.size() > 2 && !words[2].empty()
                                               ? " " + words[2]
                                               : ""));
  }
  const std::vector<std::string>& order = by_set[(dir / "good").string()];
  ASSERT_EQ(order.size(), 6u);
  EXPECT_EQ(order.front(), "plan");
  EXPECT_EQ(order.back(), "finish");
  for (int i : {1, 2}) EXPECT_TRUE(StartsWith(order[i], "predict")) << order[i];
  for (int i : {3, 4}) EXPECT_TRUE(StartsWith(order[i], "verify")) << order[i];
  EXPECT_EQ(by_set[(dir / "bad").string()].size(), 3u);  // plan, 2 predict
}

}  // namespace
}  // namespace vggt_slam
