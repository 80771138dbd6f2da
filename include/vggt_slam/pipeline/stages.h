// The stages of `vggt-slam reconstruct` (docs/cluster.md): once the
// keyframes are chosen the submaps are fixed, and each submap's network pass
// and descriptors are independent of the others, so a long run splits into
//   plan     listing, keyframe selection, the submap plan (OUT/cache/plan.json)
//   predict  the network and descriptors of the submaps of one shard
//   verify   the loop candidates of those submaps (needs every prediction)
//   finish   graph, loop decisions, exports and report (needs every
//            verification)
// all communicating through OUT/cache/. `all` runs them interleaved in one
// process, as an unstaged run; the outputs are byte-identical.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>

namespace vggt_slam {

enum class ReconstructStage { kAll, kPlan, kPredict, kVerify, kFinish };

// "all" | "plan" | "predict" | "verify" | "finish"; throws InputError naming
// --stage otherwise.
ReconstructStage ParseReconstructStage(const std::string& name);
const char* ReconstructStageName(ReconstructStage stage);

// Shard `index` of `count`: the regular submaps k with k % count == index,
// so that every shard gets early and late submaps alike.
struct Shard {
  int index = 0;
  int count = 1;

  bool Owns(int submap_index) const { return submap_index % count == index; }
  std::string Name() const;  // "I/N"
  bool Check(std::string* why) const;
};

// "I/N" with 0 <= I < N; throws InputError naming --shard otherwise.
Shard ParseShard(const std::string& text);

struct StageOptions {
  ReconstructStage stage = ReconstructStage::kAll;
  Shard shard;  // predict and verify only

  bool Check(std::string* why) const;
};

// Fixes the shard count of a stage for a cache: the first task of the stage
// records it (OUT/cache/shards_STAGE.json, created exclusively); a task with
// another count would compute submaps that belong to other shards and is
// refused with an InputError.
void ClaimShardCount(const std::filesystem::path& cache_dir,
                     ReconstructStage stage,
                     const Shard& shard);

// Ownership of one shard of one stage while a task runs: an exclusive
// advisory lock (flock) on OUT/cache/locks/STAGE_I_of_N.lock, which the
// kernel releases when the task dies however it dies, so a killed task
// leaves nothing stale. A second task of the same shard (a resubmission
// while the first still runs) waits for the first to end, then goes on and,
// with --resume, finds the work done: it never reports success for work
// that is still running, which Slurm's afterok would take at its word.
class ShardLock {
 public:
  // Takes the lock, waiting for it when another task holds it (after
  // calling `on_busy` with that task's note: host, pid, Slurm job). Throws
  // InputError when the file system refuses the lock.
  ShardLock(const std::filesystem::path& cache_dir,
            ReconstructStage stage,
            const Shard& shard,
            const std::function<void(const std::string&)>& on_busy = {});
  ~ShardLock();
  ShardLock(const ShardLock&) = delete;
  ShardLock& operator=(const ShardLock&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // The note of the task this one waited for; empty when it did not wait.
  const std::string& waited_for() const { return waited_for_; }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  std::string waited_for_;
};

}  // namespace vggt_slam
