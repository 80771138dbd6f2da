// vggt-slam query: a reconstruction's keyframes ranked by the similarity of
// their PE-Core embeddings to a text and, with a SAM 3 model, the text's
// objects in 3-D. See docs/cli.md.
#include <iostream>
#include <string>

#include "cli.h"
#include "commands.h"
#include "vggt_slam/pipeline/query.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam::cli {
namespace {

void PrintDetections(const DetectResult& result) {
  if (result.detections.empty()) {
    std::cout << "detect \"" << result.text
              << "\": not found (no instance kept; " << result.segmenter
              << ")\n";
  } else {
    std::cout << "detect \"" << result.text
              << "\": " << result.detections.size() << " instances ("
              << result.segmenter << ", " << BoxMethodName(result.box)
              << " boxes)\n";
  }
  for (const Detection& detection : result.detections) {
    const Eigen::Vector3d& c = detection.box.center;
    const Eigen::Vector3d& e = detection.box.extents;
    std::cout << "  " << detection.image_name << " instance "
              << detection.instance << "  score "
              << FormatFixed(detection.score, 3) << " x presence "
              << FormatFixed(detection.presence, 3) << "  centre ("
              << FormatFixed(c.x(), 3) << ", " << FormatFixed(c.y(), 3) << ", "
              << FormatFixed(c.z(), 3) << ")  extents " << FormatFixed(e.x(), 3)
              << " x " << FormatFixed(e.y(), 3) << " x "
              << FormatFixed(e.z(), 3) << "  " << detection.points.size()
              << " points, object " << detection.object << "\n";
  }
  if (result.objects.size() < result.detections.size()) {
    std::cout << "  " << result.objects.size() << " objects after merging "
              << "the keyframes' detections\n";
  }
  std::cout << "wrote " << result.json_path.string() << ", "
            << result.ply_path.string() << ", " << result.overlay_path.string()
            << "\n";
}

}  // namespace

int RunQuery(int argc, char** argv) {
  auto app = MakeApp("query",
                     "Rank the keyframes of a reconstruction (made with "
                     "reconstruct --semantic_model_path) by the cosine "
                     "similarity of their PE-Core CLIP embeddings to a text; "
                     "writes the ranking JSON and a contact sheet PNG. With "
                     "--segmenter_model_path, segments the best keyframes "
                     "with SAM 3 and boxes each instance of the text in 3-D "
                     "(detections JSON, PLY and PNG)");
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
  app->add_option("--segmenter_model_path",
                  options.segmenter.model_path,
                  "SAM 3 checkpoint (sam3.pt, models/download_sam3.sh): "
                  "detect the text's objects in the best keyframes");
  app->add_option("--segmenter_model_config",
                  options.segmenter.model_config,
                  "SAM 3 config JSON [default: the released SAM 3]");
  AddNamedOption(*app,
                 "--segmenter_precision",
                 &options.segmenter.precision,
                 ParsePrecision,
                 PrecisionName,
                 "fp32 (the reference), bf16 or fp16 for SAM 3");
  app->add_option("--detect_top_k",
                  options.detect_top_k,
                  "Best keyframes segmented (of the ranking)")
      ->check(CLI::PositiveNumber);
  app->add_option("--merge_overlap",
                  options.merge_overlap,
                  "Detections from different keyframes are one object when "
                  "this share of one's points lies in the other's box, in "
                  "(0, 1]");
  AddNamedOption(*app,
                 "--box",
                 &options.box,
                 ParseBoxMethod,
                 BoxMethodName,
                 "min_volume (a minimum-volume oriented box) or pca (the "
                 "released code's, as a proper rotation)");
  app->add_option("--mask_threshold",
                  options.instances.mask_threshold,
                  "A pixel is on an instance when sigmoid(mask logit) "
                  "exceeds this");
  app->add_option("--keep_threshold",
                  options.instances.keep_threshold,
                  "An instance is kept when score x presence exceeds this");
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  return RunGuarded("query", [&] {
    const QueryResult result = vggt_slam::RunQuery(options);
    std::cout << "query \"" << result.text << "\": " << result.num_keyframes
              << " keyframes, model " << result.model_id << " (text "
              << FormatFixed(result.text_s, 3) << " s, ranking "
              << FormatFixed(result.rank_s * 1e3, 3) << " ms, contact sheet "
              << FormatFixed(result.contact_sheet_s, 3) << " s)\n";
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
    if (result.detection) PrintDetections(*result.detection);
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
