// vggt-slam: the command-line front end. A table of subcommands, COLMAP style.
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "cli.h"
#include "commands.h"

namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);
};

// Add a row here for every new subcommand (declared in commands.h).
const std::vector<Command> kCommands = {
    {"evaluate", "ATE/RPE of a trajectory against ground truth (evo's numbers)",
     vggt_slam::cli::RunEvaluate},
    {"simulate", "simulated VGGT submaps through the back end (tests, ablations)",
     vggt_slam::cli::RunSimulate},
};

void PrintHelp() {
  std::cout << "vggt-slam " << VGGT_SLAM_VERSION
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
  for (const Command& command : kCommands) {
    if (name == command.name) return command.run(argc - 1, argv + 1);
  }
  std::cerr << "vggt-slam: unknown command '" << name
            << "' (see 'vggt-slam help')\n";
  return vggt_slam::cli::kExitUsage;
}
