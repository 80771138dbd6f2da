// vggt-slam: the command-line front end. A table of subcommands, COLMAP style.
//
// Built twice (tools/CMakeLists.txt): as `vggt-slam`, which links only the
// commands that start fast and replaces itself by `vggt-slam-full` (next to
// it) for the others, and as `vggt-slam-full`, which links every command.
// Loading libtorch, OpenImageIO and Ceres costs about a second per process;
// this keeps `vggt-slam evaluate` and `vggt-slam help` in milliseconds.
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <system_error>
#include <vector>

#include "cli.h"
#include "command_table.h"

namespace {

namespace fs = std::filesystem;

constexpr const char* kFullExecutable = "vggt-slam-full";

struct Command {
  const char* name;
  const char* summary;
};

// Every command, in help order. Add a row here, declare its entry point in
// commands.h and list it in full_commands.cc (vggt_slam_test checks that
// every row runs).
const std::vector<Command> kCommands = {
    {"batch", "many image folders as staged runs, on Slurm or local workers"},
    {"evaluate",
     "ATE/RPE of a trajectory against ground truth (evo's numbers)"},
    {"infer", "run VGGT on images as one submap, write its predictions"},
    {"match_score", "loop-closure match score of two images (VGGT attention)"},
    {"model_info", "validate a VGGT checkpoint, count its parameters"},
    {"query", "rank a reconstruction's keyframes by a text (PE-Core CLIP)"},
    {"reconstruct", "images in, COLMAP model + dense PLY + trajectory out"},
    {"retrieve", "SALAD descriptors of images and each one's nearest others"},
    {"simulate",
     "simulated VGGT submaps through the back end (tests, ablations)"},
};

void PrintHelp() {
  std::cout
      << "vggt-slam " << VGGT_SLAM_VERSION
      << ": dense SLAM from uncalibrated images (VGGT-SLAM 2.0)\n\n"
         "Usage: vggt-slam <command> [--option value ...]\n"
         "       vggt-slam <command> -h    lists the command's options\n\n"
         "Commands:\n";
  for (const Command& command : kCommands) {
    std::cout << "  " << command.name;
    for (size_t i = std::strlen(command.name); i < 14; ++i) std::cout << ' ';
    std::cout << command.summary << '\n';
  }
  std::cout << "  help          this list\n"
               "  version       print the version\n";
}

bool IsListed(const std::string& name) {
  for (const Command& command : kCommands) {
    if (name == command.name) return true;
  }
  return false;
}

// Replaces this process by vggt-slam-full with the same arguments, so exit
// codes, signals and the standard streams behave as if it had been run
// directly. Returns only on failure.
int ForwardToFullExecutable(int argc, char** argv) {
  std::error_code error;
  const fs::path self = fs::read_symlink("/proc/self/exe", error);
  if (!error && self.filename() == kFullExecutable) {
    std::cerr << "vggt-slam: internal error: '" << argv[1] << "' is listed but "
              << "not linked into " << kFullExecutable << "\n";
    return vggt_slam::cli::kExitFailure;
  }
  const fs::path full =
      (error ? fs::path(argv[0]) : self).parent_path() / kFullExecutable;
  std::string program = full.string();
  std::vector<char*> arguments(argv, argv + argc);
  arguments[0] = program.data();
  arguments.push_back(nullptr);
  ::execv(program.c_str(), arguments.data());
  std::cerr << "vggt-slam: cannot start " << program << " for '" << argv[1]
            << "': " << std::strerror(errno)
            << " (it is built and installed next to vggt-slam; rebuild or "
               "reinstall)\n";
  return vggt_slam::cli::kExitFailure;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    PrintHelp();
    return vggt_slam::cli::kExitUsage;
  }
  const std::string name = argv[1];
  if (name == "help" || name == "-h" || name == "--help") {
    PrintHelp();
    return vggt_slam::cli::kExitOk;
  }
  if (name == "version" || name == "--version") {
    std::cout << "vggt-slam " << VGGT_SLAM_VERSION << '\n';
    return vggt_slam::cli::kExitOk;
  }
  if (IsListed(name)) {
    if (const auto run = vggt_slam::cli::FindLinkedCommand(name)) {
      return run(argc - 1, argv + 1);
    }
    return ForwardToFullExecutable(argc, argv);
  }
  std::cerr << "vggt-slam: unknown command '" << name
            << "' (see 'vggt-slam help')\n";
  return vggt_slam::cli::kExitUsage;
}
