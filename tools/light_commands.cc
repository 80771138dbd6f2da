// The commands of `vggt-slam` itself: those whose libraries load fast.
#include "command_table.h"
#include "commands.h"

namespace vggt_slam::cli {

RunCommandFunction FindLinkedCommand(const std::string& name) {
  if (name == "evaluate") return RunEvaluate;
  return nullptr;
}

}  // namespace vggt_slam::cli
