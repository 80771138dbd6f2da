// `vggt-slam batch`: many reconstructions, each run as the stages of
// stages.h, either as Slurm job arrays (one array per stage, each stage
// after the one before it) or by a pool of worker processes on this machine.
// No scheduler of our own: Slurm does the scheduling on a cluster, and the
// local pool only keeps N tasks running in dependency order. See
// docs/cluster.md.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace vggt_slam {

// One line of the manifest: image folder, output folder, then optional
// `vggt-slam reconstruct` flags, tab-separated (the flags split on spaces).
struct BatchSet {
  std::filesystem::path image_path;
  std::filesystem::path output_path;
  std::vector<std::string> flags;
  int line = 0;  // in the manifest, for messages
};

// Reads a manifest. Blank lines and lines starting with '#' are skipped;
// relative folders are relative to the manifest's folder. Throws InputError
// naming FILE:LINE for a line without two folders, a flag that the stages
// set themselves, or an output folder named twice.
std::vector<BatchSet> ReadBatchManifest(const std::filesystem::path& manifest);

enum class BatchEngine { kLocal, kSlurm };
BatchEngine ParseBatchEngine(const std::string& name);  // "local" | "slurm"
const char* BatchEngineName(BatchEngine engine);

struct BatchOptions {
  std::filesystem::path manifest_path;
  BatchEngine engine = BatchEngine::kLocal;
  // Scripts and task logs, one folder per set; empty: MANIFEST.batch/ beside
  // the manifest.
  std::filesystem::path work_path;
  // The vggt-slam executable the tasks run; empty: this one.
  std::filesystem::path executable;
  // Tasks of the predict and of the verify stage per set.
  int num_shards = 1;
  // local: tasks running at once.
  int num_workers = 1;
  // slurm: write the scripts but submit nothing.
  bool dry_run = false;
  // slurm: passed to sbatch, for every stage, when not empty.
  std::string partition;
  std::string gres;
  std::string time;
  std::string mem;
  int cpus_per_task = 0;  // 0: Slurm's default

  bool Check(std::string* why) const;
};

// One task: a stage (with its shard) of one set.
struct BatchTask {
  int set = 0;
  std::string stage;  // plan, predict, verify, finish
  int shard = 0;
  std::vector<std::string> arguments;  // of `vggt-slam reconstruct`
  std::filesystem::path log;
};

// The tasks of one set in dependency order: plan, predict 0..N-1, verify
// 0..N-1, finish. Every task resumes (--resume 1), so a task run again
// after a failure redoes no finished submap.
std::vector<BatchTask> StageTasks(const BatchSet& set,
                                  int set_index,
                                  const BatchOptions& options);

// What a Slurm submission made of one set.
struct SlurmSet {
  std::vector<std::string> stages;             // plan, predict, verify, finish
  std::vector<std::filesystem::path> scripts;  // same order
  std::vector<std::string> job_ids;            // same order; empty: dry run
};

// Writes the four sbatch scripts of every set (job arrays for predict and
// verify, --dependency=afterok on the stage before, --kill-on-invalid-dep)
// and, unless dry_run, submits them with `sbatch --parsable`. Throws
// InputError with sbatch's message when a submission fails.
std::vector<SlurmSet> SubmitToSlurm(const std::vector<BatchSet>& sets,
                                    const BatchOptions& options);

struct LocalBatchResult {
  int num_tasks = 0;
  int num_failed = 0;   // exited non-zero
  int num_skipped = 0;  // after a failed task of their set
  std::vector<std::string>
      failures;  // "set N (OUT): stage I/N failed, see LOG"
};

// Runs every set's tasks with up to num_workers child processes at once, in
// dependency order; a failed task stops its own set only.
LocalBatchResult RunLocalBatch(const std::vector<BatchSet>& sets,
                               const BatchOptions& options);

}  // namespace vggt_slam
