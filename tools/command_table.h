// The subcommands an executable has linked in. `vggt-slam` links only the
// commands that start in milliseconds (no libtorch, OpenImageIO or Ceres to
// load) and hands every other command to `vggt-slam-full`, which sits next
// to it and links them all (tools/vggt_slam.cc).
#pragma once

#include <string>

namespace vggt_slam::cli {

using RunCommandFunction = int (*)(int argc, char** argv);

// The entry point of `name` in this executable, or nullptr when another
// executable has it. Defined once per executable (light_commands.cc,
// full_commands.cc).
RunCommandFunction FindLinkedCommand(const std::string& name);

}  // namespace vggt_slam::cli
