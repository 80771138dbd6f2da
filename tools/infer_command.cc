// vggt-slam infer: runs VGGT on a set of images as one submap and writes the
// predictions as safetensors. See docs/cli.md.
#include <iostream>
#include <string>
#include <vector>

#include "cli.h"
#include "commands.h"
#include "vggt_flags.h"
#include "vggt_slam/io/image.h"
#include "vggt_slam/nn/vggt.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam::cli {
int RunInfer(int argc, char** argv) {
  auto app = MakeApp("infer",
                     "Run VGGT on images as one submap; write poses, "
                     "intrinsics, depth (and points) as safetensors");
  VggtOptions options;
  AddModelFlags(*app, &options);
  std::string image_path;
  std::string image_list;
  std::string output_path;
  std::string heads = "depth";
  std::string preprocess = "crop";
  auto* path_option = app->add_option(
      "--image_path", image_path, "Folder of images (sorted by name)");
  auto* list_option = app->add_option(
      "--image_list",
      image_list,
      "Text file with one image path per line (relative to the file)");
  path_option->excludes(list_option);
  app->add_option("--output_path", output_path, "Output .safetensors file")
      ->required();
  app->add_option(
      "--heads",
      heads,
      "Dense heads to run, comma separated: depth, point, or none (the "
      "camera head always runs)");
  app->add_option("--preprocess",
                  preprocess,
                  "Reference preprocessing: crop (width 518) or pad (long "
                  "side 518, white padding)")
      ->check(CLI::IsMember({"crop", "pad"}));
  app->add_option("--dpt_frames_per_chunk",
                  options.dpt_frames_per_chunk,
                  "Frames per DPT head pass (bounds peak memory; 0: all)")
      ->check(CLI::NonNegativeNumber);
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  if (image_path.empty() == image_list.empty()) {
    std::cerr << "vggt-slam infer: give exactly one of --image_path and "
                 "--image_list (see 'vggt-slam infer -h')\n";
    return kExitUsage;
  }
  return RunGuarded("infer", [&] {
    options.depth_head = false;
    for (const std::string& head : Split(heads, ',')) {
      const std::string_view name = Trim(head);
      if (name == "depth") {
        options.depth_head = true;
      } else if (name == "point") {
        options.point_head = true;
      } else if (!name.empty() && name != "none") {
        VGGT_SLAM_THROW_INPUT("--heads: unknown head '"
                              << name << "'; valid: depth, point, none");
      }
    }
    const std::vector<std::filesystem::path> files =
        image_list.empty() ? ListImageFiles(image_path)
                           : ReadImageList(image_list);
    std::vector<ImageU8> images;
    for (const auto& file : files) images.push_back(ReadImage(file));
    PreprocessOptions preprocess_options;
    preprocess_options.mode = ParsePreprocessMode(preprocess);
    const ImageBatch batch = PreprocessImages(images, preprocess_options);
    const VggtPredictor predictor(options);
    const VggtPrediction prediction = predictor.Predict(batch);
    WriteVggtPrediction(output_path, batch, prediction);
    std::cout << "wrote " << prediction.num_frames << " frames of "
              << prediction.width << "x" << prediction.height << " ("
              << ComputeDeviceName(predictor.device()) << ", "
              << PrecisionName(predictor.precision()) << ") to " << output_path
              << "\n";
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
