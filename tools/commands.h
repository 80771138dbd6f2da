// One entry point per subcommand. Each parses its options and calls a typed
// library function; see docs/cli.md.
#pragma once

namespace vggt_slam::cli {

int RunBatch(int argc, char** argv);        // tools/batch_command.cc
int RunEvaluate(int argc, char** argv);     // tools/evaluate_command.cc
int RunInfer(int argc, char** argv);        // tools/infer_command.cc
int RunMatchScore(int argc, char** argv);   // tools/match_score_command.cc
int RunModelInfo(int argc, char** argv);    // tools/model_info_command.cc
int RunQuery(int argc, char** argv);        // tools/query_command.cc
int RunReconstruct(int argc, char** argv);  // tools/reconstruct_command.cc
int RunRetrieve(int argc, char** argv);     // tools/retrieve_command.cc
int RunSimulate(int argc, char** argv);     // tools/simulate_command.cc

}  // namespace vggt_slam::cli
