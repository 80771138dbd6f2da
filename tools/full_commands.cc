// The commands of `vggt-slam-full`: all of them.
#include <map>

#include "command_table.h"
#include "commands.h"

namespace vggt_slam::cli {

RunCommandFunction FindLinkedCommand(const std::string& name) {
  static const std::map<std::string, RunCommandFunction> kLinked = {
      {"batch", RunBatch},
      {"evaluate", RunEvaluate},
      {"infer", RunInfer},
      {"match_score", RunMatchScore},
      {"model_info", RunModelInfo},
      {"query", RunQuery},
      {"reconstruct", RunReconstruct},
      {"retrieve", RunRetrieve},
      {"simulate", RunSimulate},
  };
  const auto found = kLinked.find(name);
  return found == kLinked.end() ? nullptr : found->second;
}

}  // namespace vggt_slam::cli
