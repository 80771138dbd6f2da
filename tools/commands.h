// One entry point per subcommand. Each parses its options and calls a typed
// library function; see docs/cli.md.
#pragma once

namespace vggt_slam::cli {

int RunEvaluate(int argc, char** argv);  // tools/evaluate_command.cc
int RunSimulate(int argc, char** argv);  // tools/simulate_command.cc

}  // namespace vggt_slam::cli
