// vggt-slam query: a reconstruction's keyframes ranked by the similarity of
// their PE-Core embeddings to a text. See docs/cli.md.
#include <iostream>
#include <string>

#include "cli.h"
#include "commands.h"
#include "vggt_slam/pipeline/query.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam::cli {

int RunQuery(int argc, char** argv) {
  auto app = MakeApp("query",
                     "Rank the keyframes of a reconstruction (made with "
                     "reconstruct --semantic_model_path) by the cosine "
                     "similarity of their PE-Core CLIP embeddings to a text; "
                     "writes the ranking JSON and a contact sheet PNG");
  QueryOptions options;
  bool print_tokens = false;
  app->add_option("--input_path",
                  options.input_path,
                  "Output folder of reconstruct, with "
                  "semantic/keyframe_embeddings.safetensors [required]");
  app->add_option("--text", options.text, "What to look for, e.g. backpack");
  app->add_option("--top_k", options.top_k, "Keyframes listed and drawn")
      ->check(CLI::PositiveNumber);
  app->add_option("--output_path",
                  options.output_path,
                  "Ranking JSON; the contact sheet goes beside it as .png "
                  "[default: INPUT/semantic/query.json]");
  app->add_option("--semantic_model_path",
                  options.semantic_model_path,
                  "PE-Core checkpoint [default: the one the embeddings were "
                  "made with]");
  app->add_option("--semantic_model_config",
                  options.semantic_model_config,
                  "PE-Core config JSON [default: the embeddings' one]");
  app->add_option("--print_tokens",
                  print_tokens,
                  "Also print the text's CLIP token ids: 0 or 1");
  AddNamedOption(*app,
                 "--device",
                 &options.device,
                 ParseComputeDevice,
                 ComputeDeviceName,
                 "auto, cpu or cuda");
  app->add_option("--num_threads",
                  options.num_threads,
                  "CPU threads for libtorch (0: its default)")
      ->check(CLI::NonNegativeNumber);
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  return RunGuarded("query", [&] {
    const QueryResult result = vggt_slam::RunQuery(options);
    std::cout << "query \"" << result.text << "\": " << result.num_keyframes
              << " keyframes, model " << result.model_id << " (text "
              << FormatFixed(result.text_s, 3) << " s, ranking "
              << FormatFixed(result.rank_s * 1e3, 3) << " ms)\n";
    if (print_tokens) {
      std::cout << "tokens:";
      for (int64_t id : result.tokens) std::cout << ' ' << id;
      std::cout << '\n';
    }
    for (const QueryMatch& match : result.matches) {
      std::cout << "  " << match.rank << "  " << FormatFixed(match.score, 4)
                << "  " << match.keyframe.image_name << "  (keyframe "
                << match.keyframe.keyframe_index << ", submap "
                << match.keyframe.submap << ")\n";
    }
    std::cout << "wrote " << result.json_path.string() << ", "
              << result.contact_sheet_path.string() << "\n";
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
