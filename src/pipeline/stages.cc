#include "vggt_slam/pipeline/stages.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <system_error>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace fs = std::filesystem;
using nlohmann::json;

ReconstructStage ParseReconstructStage(const std::string& name) {
  for (ReconstructStage stage : {ReconstructStage::kAll,
                                 ReconstructStage::kPlan,
                                 ReconstructStage::kPredict,
                                 ReconstructStage::kVerify,
                                 ReconstructStage::kFinish}) {
    if (name == ReconstructStageName(stage)) return stage;
  }
  VGGT_SLAM_THROW_INPUT("--stage: unknown value '"
                        << name
                        << "'; valid: all, plan, predict, verify, finish");
}

const char* ReconstructStageName(ReconstructStage stage) {
  switch (stage) {
    case ReconstructStage::kAll:
      return "all";
    case ReconstructStage::kPlan:
      return "plan";
    case ReconstructStage::kPredict:
      return "predict";
    case ReconstructStage::kVerify:
      return "verify";
    case ReconstructStage::kFinish:
      return "finish";
  }
  return "all";
}

std::string Shard::Name() const {
  return std::to_string(index) + "/" + std::to_string(count);
}

bool Shard::Check(std::string* why) const {
  if (why != nullptr) why->clear();
  VGGT_SLAM_CHECK_OPTION_NAMED(count >= 1, "--shard", Name(), "I/N, N >= 1");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      index >= 0 && index < count, "--shard", Name(), "I/N with 0 <= I < N");
  return true;
}

Shard ParseShard(const std::string& text) {
  const std::vector<std::string> parts = Split(text, '/');
  Shard shard;
  std::optional<long long> index;
  std::optional<long long> count;
  if (parts.size() == 2) {
    index = ParseInt(Trim(parts[0]));
    count = ParseInt(Trim(parts[1]));
  }
  if (!index || !count || *count < 1 || *count > 1000000 || *index < 0 ||
      *index >= *count) {
    VGGT_SLAM_THROW_INPUT(
        "--shard: expected I/N with 0 <= I < N (e.g. 0/4), "
        "got '"
        << text << "'");
  }
  shard.index = static_cast<int>(*index);
  shard.count = static_cast<int>(*count);
  return shard;
}

bool StageOptions::Check(std::string* why) const {
  if (why != nullptr) why->clear();
  if (!shard.Check(why)) return false;
  VGGT_SLAM_CHECK_OPTION_NAMED(stage == ReconstructStage::kPredict ||
                                   stage == ReconstructStage::kVerify ||
                                   shard.count == 1,
                               "--shard",
                               shard.Name(),
                               "given only with --stage predict or verify");
  return true;
}

namespace {

std::string HostName() {
  char host[256] = "host";
  ::gethostname(host, sizeof(host) - 1);
  return host;
}

}  // namespace

void ClaimShardCount(const fs::path& cache_dir,
                     ReconstructStage stage,
                     const Shard& shard) {
  const fs::path path = cache_dir / (std::string("shards_") +
                                     ReconstructStageName(stage) + ".json");
  const json claim = {{"stage", ReconstructStageName(stage)},
                      {"num_shards", shard.count}};
  // Written under a name of this task's own (host and pid: pids repeat
  // across hosts and containers), then linked into place: link() fails on an
  // existing file, so exactly one task's claim wins, complete.
  const fs::path temp = fs::path(path.string() + ".claim." + HostName() + "." +
                                 std::to_string(::getpid()));
  WriteFileAtomically(temp,
                      [&](std::ostream& out) { out << claim.dump() << "\n"; });
  const int linked = ::link(temp.c_str(), path.c_str());
  const int link_error = errno;
  std::error_code ignored;
  fs::remove(temp, ignored);
  if (linked == 0) return;
  if (link_error != EEXIST) {
    VGGT_SLAM_THROW_INPUT("cannot create " << path.string() << ": "
                                           << std::strerror(link_error)
                                           << "; the cache needs a file "
                                              "system with hard links "
                                              "(docs/cluster.md)");
  }
  const json existing = json::parse(ReadTextFile(path), nullptr, false);
  const int count =
      existing.is_object() ? existing.value("num_shards", -1) : -1;
  if (count != shard.count) {
    VGGT_SLAM_THROW_INPUT(
        "--shard " << shard.Name() << ": " << path.string() << " says the "
                   << ReconstructStageName(stage) << " stage of this run has "
                   << count << " shards, so shard " << shard.Name()
                   << " would write submaps of other shards; use N = " << count
                   << ", or delete " << path.string()
                   << " once no task of that stage runs");
  }
}

ShardLock::ShardLock(const fs::path& cache_dir,
                     ReconstructStage stage,
                     const Shard& shard,
                     const std::function<void(const std::string&)>& on_busy) {
  const fs::path folder = cache_dir / "locks";
  CreateWritableDirectory(folder);
  path_ = folder / (std::string(ReconstructStageName(stage)) + "_" +
                    std::to_string(shard.index) + "_of_" +
                    std::to_string(shard.count) + ".lock");
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    VGGT_SLAM_THROW_INPUT("cannot open the shard lock "
                          << path_.string() << ": " << std::strerror(errno));
  }
  const auto lock = [&](int mode) {
    if (::flock(fd_, mode) == 0) return true;
    const int error = errno;
    if (error == EWOULDBLOCK) return false;
    ::close(fd_);
    fd_ = -1;
    VGGT_SLAM_THROW_INPUT("cannot lock " << path_.string() << ": "
                                         << std::strerror(error)
                                         << "; the cache needs a file system "
                                            "with flock (docs/cluster.md)");
  };
  if (!lock(LOCK_EX | LOCK_NB)) {
    waited_for_ = Trim(ReadTextFile(path_));
    if (waited_for_.empty()) waited_for_ = "a task that left no note";
    if (on_busy) on_busy(waited_for_);
    lock(LOCK_EX);
  }
  const char* job = std::getenv("SLURM_JOB_ID");
  const std::string note =
      "host " + HostName() + ", pid " + std::to_string(::getpid()) +
      (job != nullptr ? std::string(", Slurm job ") + job : "") + "\n";
  // The note is informative only; the lock is held either way.
  if (::ftruncate(fd_, 0) == 0) {
    [[maybe_unused]] const ssize_t written =
        ::write(fd_, note.data(), note.size());
  }
}

ShardLock::~ShardLock() {
  if (fd_ >= 0) ::close(fd_);  // closing releases the flock
}

}  // namespace vggt_slam
