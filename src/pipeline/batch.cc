#include "vggt_slam/pipeline/batch.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/progress.h"
#include "vggt_slam/util/string.h"

extern char** environ;

namespace vggt_slam {
namespace fs = std::filesystem;
namespace {

// The stages set these themselves for every task.
const std::set<std::string>& StageFlags() {
  static const std::set<std::string> flags = {"--image_path",
                                              "--output_path",
                                              "--video_path",
                                              "--stage",
                                              "--shard",
                                              "--resume"};
  return flags;
}

fs::path SetFolder(const BatchOptions& options, int set_index) {
  char name[32];
  std::snprintf(name, sizeof(name), "set_%03d", set_index);
  return options.work_path / name;
}

fs::path Executable(const BatchOptions& options) {
  if (!options.executable.empty()) return fs::absolute(options.executable);
  return fs::read_symlink("/proc/self/exe");
}

// Single quotes for the shell: everything literal, ' itself as '\''.
std::string ShellQuoted(const std::string& word) {
  std::string quoted = "'";
  for (char c : word) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

// Runs a command line through the shell; returns its exit code, its stdout
// in `output` and its stderr in `errors` (sites' sbatch wrappers print notes
// there, which must not be taken for the job id).
int RunCapturing(const std::string& command,
                 std::string* output,
                 std::string* errors) {
  const fs::path stderr_file =
      fs::temp_directory_path() /
      ("vggt-slam-sbatch." + std::to_string(::getpid()) + ".err");
  FILE* pipe = ::popen(
      (command + " 2>" + ShellQuoted(stderr_file.string())).c_str(), "r");
  if (pipe == nullptr) {
    VGGT_SLAM_THROW_INPUT("cannot run " << command << ": "
                                        << std::strerror(errno));
  }
  char buffer[4096];
  size_t read = 0;
  while ((read = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) {
    output->append(buffer, read);
  }
  const int status = ::pclose(pipe);
  *errors = ReadTextFile(stderr_file);
  std::error_code ignored;
  fs::remove(stderr_file, ignored);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

const char* const kStages[] = {"plan", "predict", "verify", "finish"};

bool IsSharded(const std::string& stage) {
  return stage == "predict" || stage == "verify";
}

// `reconstruct ... --resume 1 --stage STAGE`, without the shard.
std::vector<std::string> StageArguments(const BatchSet& set,
                                        const std::string& stage) {
  std::vector<std::string> arguments = {"reconstruct",
                                        "--image_path",
                                        set.image_path.string(),
                                        "--output_path",
                                        set.output_path.string()};
  arguments.insert(arguments.end(), set.flags.begin(), set.flags.end());
  arguments.insert(arguments.end(), {"--resume", "1", "--stage", stage});
  return arguments;
}

std::string SlurmScript(const BatchSet& set,
                        int set_index,
                        const std::string& stage,
                        const BatchOptions& options) {
  const fs::path logs = SetFolder(options, set_index) / "logs";
  std::ostringstream script;
  script << "#!/bin/bash\n"
         << "# vggt-slam batch: set " << set_index << " ("
         << set.output_path.string() << "), stage " << stage << ".\n"
         << "# Resubmitting it redoes no finished work (--resume 1).\n"
         << "#SBATCH --job-name=vggt-slam." << set_index << "." << stage
         << "\n";
  if (IsSharded(stage)) {
    script << "#SBATCH --array=0-" << options.num_shards - 1 << "\n"
           << "#SBATCH --output=" << (logs / (stage + "_%a.log")).string()
           << "\n";
  } else {
    script << "#SBATCH --output=" << (logs / (stage + ".log")).string() << "\n";
  }
  const auto directive = [&](const char* name, const std::string& value) {
    if (!value.empty()) script << "#SBATCH --" << name << "=" << value << "\n";
  };
  directive("partition", options.partition);
  // Every stage, plan and finish too: they resolve the networks (device,
  // precision) to check the cache's fingerprint, and `--device auto` must
  // resolve alike everywhere.
  directive("gres", options.gres);
  directive("time", options.time);
  directive("mem", options.mem);
  if (options.cpus_per_task > 0) {
    directive("cpus-per-task", std::to_string(options.cpus_per_task));
  }
  // The array index is the shard.
  script << "set -eu\n"
         << "exec " << ShellQuoted(Executable(options).string());
  for (const std::string& argument : StageArguments(set, stage)) {
    script << " " << ShellQuoted(argument);
  }
  if (IsSharded(stage)) {
    script << " --shard \"${SLURM_ARRAY_TASK_ID}/" << options.num_shards
           << "\"";
  }
  script << "\n";
  return script.str();
}

}  // namespace

std::vector<BatchSet> ReadBatchManifest(const fs::path& manifest) {
  const std::vector<std::string> lines = ReadLines(manifest);
  const fs::path base = fs::absolute(manifest).parent_path();
  std::vector<BatchSet> sets;
  std::map<fs::path, int> outputs;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = Trim(lines[i]);
    if (line.empty() || line.front() == '#') continue;
    const std::string where =
        manifest.string() + ":" + std::to_string(i + 1) + ": ";
    const std::vector<std::string> fields = Split(line, '\t');
    if (fields.size() < 2 || Trim(fields[0]).empty() ||
        Trim(fields[1]).empty()) {
      VGGT_SLAM_THROW_INPUT(where << "expected IMAGE_FOLDER<TAB>OUTPUT_FOLDER"
                                     "[<TAB>reconstruct flags]");
    }
    BatchSet set;
    set.line = static_cast<int>(i + 1);
    set.image_path = base / std::string(Trim(fields[0]));
    set.output_path = base / std::string(Trim(fields[1]));
    for (size_t f = 2; f < fields.size(); ++f) {
      for (const std::string_view word : SplitFields(fields[f])) {
        const std::string flag(word);
        if (StageFlags().count(flag.substr(0, flag.find('=')))) {
          VGGT_SLAM_THROW_INPUT(where << flag
                                      << " is not a manifest flag: the "
                                         "first two columns name the image "
                                         "folder and the output folder, and "
                                         "the batch sets the stages; remove "
                                         "it");
        }
        set.flags.push_back(flag);
      }
    }
    const fs::path output = set.output_path.lexically_normal();
    if (const auto seen = outputs.find(output); seen != outputs.end()) {
      VGGT_SLAM_THROW_INPUT(where << "output folder " << output.string()
                                  << " is also the one of line " << seen->second
                                  << "; every set needs its own");
    }
    outputs[output] = set.line;
    sets.push_back(std::move(set));
  }
  if (sets.empty()) {
    VGGT_SLAM_THROW_INPUT(manifest.string()
                          << ": no sets (lines IMAGE_FOLDER<TAB>"
                             "OUTPUT_FOLDER)");
  }
  return sets;
}

BatchEngine ParseBatchEngine(const std::string& name) {
  if (name == "local") return BatchEngine::kLocal;
  if (name == "slurm") return BatchEngine::kSlurm;
  VGGT_SLAM_THROW_INPUT("--engine: unknown value '" << name
                                                    << "'; valid: local, "
                                                       "slurm");
}

const char* BatchEngineName(BatchEngine engine) {
  return engine == BatchEngine::kSlurm ? "slurm" : "local";
}

bool BatchOptions::Check(std::string* why) const {
  if (why != nullptr) why->clear();
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !manifest_path.empty(), "--manifest", "nothing", "given");
  VGGT_SLAM_CHECK_OPTION_NAMED(num_shards >= 1 && num_shards <= 100000,
                               "--shards",
                               num_shards,
                               "in [1, 100000]");
  VGGT_SLAM_CHECK_OPTION_NAMED(num_workers >= 1 && num_workers <= 1024,
                               "--workers",
                               num_workers,
                               "in [1, 1024]");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      cpus_per_task >= 0, "--cpus_per_task", cpus_per_task, ">= 0");
  // They go into #SBATCH lines verbatim, where a space would start another
  // option and a line break another line; Slurm expands % in --output.
  const auto plain = [](const std::string& value) {
    for (unsigned char c : value) {
      if (c <= ' ' || c == 0x7f || c == '%') return false;
    }
    return true;
  };
  VGGT_SLAM_CHECK_OPTION_NAMED(
      plain(partition), "--partition", partition, "no spaces or %");
  VGGT_SLAM_CHECK_OPTION_NAMED(plain(gres), "--gres", gres, "no spaces or %");
  VGGT_SLAM_CHECK_OPTION_NAMED(plain(time), "--time", time, "no spaces or %");
  VGGT_SLAM_CHECK_OPTION_NAMED(plain(mem), "--mem", mem, "no spaces or %");
  VGGT_SLAM_CHECK_OPTION_NAMED(plain(fs::absolute(work_path).string()),
                               "--work_path",
                               work_path.string(),
                               "a folder whose path has no spaces or % (the "
                               "sbatch scripts name their logs in it)");
  return true;
}

std::vector<BatchTask> StageTasks(const BatchSet& set,
                                  int set_index,
                                  const BatchOptions& options) {
  const fs::path logs = SetFolder(options, set_index) / "logs";
  std::vector<BatchTask> tasks;
  for (const char* stage : kStages) {
    const int shards = IsSharded(stage) ? options.num_shards : 1;
    for (int shard = 0; shard < shards; ++shard) {
      BatchTask task;
      task.set = set_index;
      task.stage = stage;
      task.shard = shard;
      task.arguments = StageArguments(set, stage);
      if (IsSharded(stage)) {
        task.arguments.insert(
            task.arguments.end(),
            {"--shard", std::to_string(shard) + "/" + std::to_string(shards)});
        task.log =
            logs / (std::string(stage) + "_" + std::to_string(shard) + ".log");
      } else {
        task.log = logs / (std::string(stage) + ".log");
      }
      tasks.push_back(std::move(task));
    }
  }
  return tasks;
}

std::vector<SlurmSet> SubmitToSlurm(const std::vector<BatchSet>& sets,
                                    const BatchOptions& options) {
  std::vector<SlurmSet> submitted_sets;
  for (size_t s = 0; s < sets.size(); ++s) {
    const int set_index = static_cast<int>(s);
    const fs::path folder = SetFolder(options, set_index);
    CreateWritableDirectory(folder / "logs");
    SlurmSet result;
    for (const char* stage : kStages) {
      const fs::path script = folder / (std::string(stage) + ".sbatch");
      const std::string text = SlurmScript(sets[s], set_index, stage, options);
      WriteFileAtomically(script, [&](std::ostream& out) { out << text; });
      fs::permissions(script,
                      fs::perms::owner_exec | fs::perms::group_exec,
                      fs::perm_options::add);
      result.stages.push_back(stage);
      result.scripts.push_back(script);
      if (options.dry_run) continue;
      std::string command = "sbatch --parsable --kill-on-invalid-dep=yes";
      if (!result.job_ids.empty()) {
        command += " --dependency=afterok:" + result.job_ids.back();
      }
      command += " " + ShellQuoted(script.string());
      std::string output;
      std::string errors;
      const int code = RunCapturing(command, &output, &errors);
      // --parsable prints "ID" or "ID;CLUSTER" on its last line.
      const std::vector<std::string> lines = Split(Trim(output), '\n');
      const std::string last = lines.empty() ? "" : lines.back();
      const std::string id(Trim(last.substr(0, last.find(';'))));
      const bool numeric = !id.empty() && id.find_first_not_of("0123456789") ==
                                              std::string::npos;
      if (code != 0 || !numeric) {
        std::string queued;
        for (const SlurmSet& done : submitted_sets) {
          for (const std::string& job : done.job_ids) queued += " " + job;
        }
        for (const std::string& job : result.job_ids) queued += " " + job;
        VGGT_SLAM_THROW_INPUT(
            "sbatch " << script.string() << " failed (exit " << code
                      << "): " << std::string(Trim(errors + " " + output))
                      << (queued.empty()
                              ? ""
                              : "; already submitted, cancel with: scancel" +
                                    queued));
      }
      result.job_ids.push_back(id);
    }
    submitted_sets.push_back(std::move(result));
  }
  return submitted_sets;
}

LocalBatchResult RunLocalBatch(const std::vector<BatchSet>& sets,
                               const BatchOptions& options) {
  struct Node {
    BatchTask task;
    std::vector<size_t> needs;
    enum { kWaiting, kRunning, kDone, kFailed, kSkipped } state = kWaiting;
  };
  std::vector<Node> nodes;
  for (size_t s = 0; s < sets.size(); ++s) {
    std::map<std::string, std::vector<size_t>> by_stage;
    for (BatchTask& task : StageTasks(sets[s], static_cast<int>(s), options)) {
      by_stage[task.stage].push_back(nodes.size());
      nodes.push_back({std::move(task), {}});
    }
    // Each stage needs every task of the stage before it.
    const char* previous = nullptr;
    for (const char* stage : kStages) {
      if (previous != nullptr) {
        for (size_t n : by_stage[stage]) nodes[n].needs = by_stage[previous];
      }
      previous = stage;
    }
    CreateWritableDirectory(SetFolder(options, static_cast<int>(s)) / "logs");
  }
  const std::string executable = Executable(options).string();
  LocalBatchResult result;
  result.num_tasks = static_cast<int>(nodes.size());
  ProgressBar progress("batch", result.num_tasks);
  std::map<pid_t, size_t> running;
  int finished = 0;
  const auto fail = [&](size_t n, const std::string& how) {
    Node& node = nodes[n];
    node.state = Node::kFailed;
    ++finished;
    ++result.num_failed;
    const BatchSet& set = sets[node.task.set];
    std::string failure = "set " + std::to_string(node.task.set) + " (" +
                          set.output_path.string() + "): " + node.task.stage +
                          (IsSharded(node.task.stage)
                               ? " " + std::to_string(node.task.shard) + "/" +
                                     std::to_string(options.num_shards)
                               : "") +
                          " " + how + ", see " + node.task.log.string();
    LogWarning(failure);
    result.failures.push_back(std::move(failure));
  };
  const auto start = [&](size_t n) {
    Node& node = nodes[n];
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions,
                                     STDOUT_FILENO,
                                     node.task.log.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    std::vector<std::string> words = {executable};
    words.insert(
        words.end(), node.task.arguments.begin(), node.task.arguments.end());
    std::vector<char*> argv;
    for (std::string& word : words) argv.push_back(word.data());
    argv.push_back(nullptr);
    pid_t pid = 0;
    const int error = posix_spawn(
        &pid, executable.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (error != 0) {
      fail(n, std::string("could not start (") + std::strerror(error) + ")");
      return;
    }
    node.state = Node::kRunning;
    running[pid] = n;
  };
  while (finished < result.num_tasks) {
    for (size_t n = 0; n < nodes.size() &&
                       static_cast<int>(running.size()) < options.num_workers;
         ++n) {
      Node& node = nodes[n];
      if (node.state != Node::kWaiting) continue;
      bool ready = true;
      bool blocked = false;
      for (size_t need : node.needs) {
        ready = ready && nodes[need].state == Node::kDone;
        blocked = blocked || nodes[need].state == Node::kFailed ||
                  nodes[need].state == Node::kSkipped;
      }
      if (blocked) {
        node.state = Node::kSkipped;
        ++result.num_skipped;
        ++finished;
      } else if (ready) {
        start(n);
      }
    }
    if (running.empty()) continue;  // only skips happened this round
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      VGGT_SLAM_THROW_INPUT(
          "batch: waiting for the tasks failed: " << std::strerror(errno));
    }
    const auto found = running.find(pid);
    if (found == running.end()) continue;
    const size_t n = found->second;
    running.erase(found);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      nodes[n].state = Node::kDone;
      ++finished;
    } else {
      fail(
          n,
          WIFEXITED(status)
              ? "failed (exit " + std::to_string(WEXITSTATUS(status)) + ")"
              : "was killed (signal " + std::to_string(WTERMSIG(status)) + ")");
    }
    progress.Update(finished,
                    std::to_string(running.size()) + " running, " +
                        std::to_string(result.num_failed) + " failed");
  }
  progress.Finish();
  return result;
}

}  // namespace vggt_slam
