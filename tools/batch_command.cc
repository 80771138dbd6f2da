// vggt-slam batch: many image folders reconstructed as the stages of a
// staged run, as Slurm job arrays or by a pool of local workers. See
// docs/cluster.md and docs/cli.md.
#include <iostream>
#include <string>

#include "cli.h"
#include "commands.h"
#include "vggt_slam/pipeline/batch.h"
#include "vggt_slam/util/logging.h"

namespace vggt_slam::cli {

int RunBatch(int argc, char** argv) {
  auto app = MakeApp("batch",
                     "Reconstruct every set of a manifest as staged runs "
                     "(plan, predict, verify, finish): as Slurm job arrays "
                     "or with local worker processes");
  BatchOptions options;
  bool quiet = false;
  app->add_option("--manifest",
                  options.manifest_path,
                  "TSV file, one set per line: IMAGE_FOLDER<TAB>OUTPUT_FOLDER"
                  "[<TAB>reconstruct flags]; relative folders are relative "
                  "to the manifest [required]");
  AddNamedOption(*app,
                 "--engine",
                 &options.engine,
                 ParseBatchEngine,
                 BatchEngineName,
                 "slurm (sbatch job arrays with afterok dependencies) or "
                 "local (worker processes on this machine)");
  app->add_option("--shards",
                  options.num_shards,
                  "Tasks of the predict and of the verify stage per set")
      ->check(CLI::PositiveNumber);
  app->add_option(
         "--workers", options.num_workers, "local: tasks running at once")
      ->check(CLI::PositiveNumber);
  app->add_option("--work_path",
                  options.work_path,
                  "Scripts and task logs, a folder per set [default: "
                  "MANIFEST.batch beside the manifest]");
  app->add_option("--executable",
                  options.executable,
                  "The vggt-slam the tasks run [default: this one]");
  app->add_option("--dry_run",
                  options.dry_run,
                  "slurm: write the sbatch scripts, submit nothing: 0 or 1");
  app->add_option(
      "--partition", options.partition, "slurm: sbatch --partition");
  app->add_option("--gres",
                  options.gres,
                  "slurm: sbatch --gres for every task, e.g. gpu:1");
  app->add_option("--time", options.time, "slurm: sbatch --time per task");
  app->add_option("--mem", options.mem, "slurm: sbatch --mem per task");
  app->add_option("--cpus_per_task",
                  options.cpus_per_task,
                  "slurm: sbatch --cpus-per-task (0: Slurm's default)")
      ->check(CLI::NonNegativeNumber);
  app->add_flag("--quiet", quiet, "Only warnings and errors");
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  if (options.work_path.empty() && !options.manifest_path.empty()) {
    options.work_path = options.manifest_path.string() + ".batch";
  }
  std::string why;
  if (!options.Check(&why)) {
    std::cerr << app->get_name() << ": " << why << " (see '" << app->get_name()
              << " -h')\n";
    return kExitUsage;
  }
  if (quiet) SetLogLevel(LogLevel::kQuiet);
  return RunGuarded("batch", [&] {
    const std::vector<BatchSet> sets = ReadBatchManifest(options.manifest_path);
    if (options.engine == BatchEngine::kSlurm) {
      const std::vector<SlurmSet> submitted = SubmitToSlurm(sets, options);
      for (size_t s = 0; s < submitted.size(); ++s) {
        std::cout << "set " << s << " (" << sets[s].output_path.string()
                  << "):";
        for (size_t i = 0; i < submitted[s].scripts.size(); ++i) {
          std::cout << " " << submitted[s].stages[i] << " "
                    << (options.dry_run ? submitted[s].scripts[i].string()
                                        : submitted[s].job_ids[i]);
        }
        std::cout << "\n";
      }
      std::cout << (options.dry_run ? "wrote" : "submitted") << " "
                << 4 * sets.size() << " sbatch scripts under "
                << options.work_path.string() << "\n";
      return kExitOk;
    }
    const LocalBatchResult result = RunLocalBatch(sets, options);
    for (const std::string& failure : result.failures) {
      std::cerr << "batch: " << failure << "\n";
    }
    std::cout << "batch: " << sets.size() << " sets, "
              << result.num_tasks - result.num_failed - result.num_skipped
              << " of " << result.num_tasks << " tasks done, "
              << result.num_failed << " failed, " << result.num_skipped
              << " skipped; logs under " << options.work_path.string() << "\n";
    return result.num_failed == 0 ? kExitOk : kExitFailure;
  });
}

}  // namespace vggt_slam::cli
