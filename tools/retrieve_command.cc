// vggt-slam retrieve: SALAD descriptors of a folder of images and each
// image's nearest other images. See docs/cli.md.
#include <iostream>
#include <string>

#include "cli.h"
#include "commands.h"
#include "vggt_slam/pipeline/image_retrieval.h"

namespace vggt_slam::cli {

int RunRetrieve(int argc, char** argv) {
  auto app = MakeApp("retrieve",
                     "SALAD global descriptors of every image in a folder and, "
                     "per image, its nearest other images by L2 distance "
                     "(for tuning --lc_threshold)");
  ImageRetrievalOptions options;
  std::string model_path, model_config, image_path, output_path,
      descriptors_path;
  std::string device = "auto", precision = "fp32";
  app->add_option("--retrieval_model_path",
                  model_path,
                  "SALAD checkpoint: dino_salad.ckpt, a Lightning .ckpt, a "
                  ".pt state_dict or safetensors")
      ->required();
  app->add_option("--model_config",
                  model_config,
                  "SALAD config JSON (models/configs/salad-*.json) [default: "
                  "built-in salad-dinov2-b14]");
  app->add_option("--image_path", image_path, "Folder of images")->required();
  app->add_option("--top_k", options.top_k, "Neighbours listed per image")
      ->check(CLI::PositiveNumber);
  app->add_option("--output_path",
                  output_path,
                  "Neighbours JSON [default: printed to stdout]");
  app->add_option("--descriptors_path",
                  descriptors_path,
                  "Also write the descriptors (N x D, F32) as safetensors");
  app->add_option("--device", device, "auto, cpu or cuda")
      ->check(CLI::IsMember({"auto", "cpu", "cuda"}));
  app->add_option("--precision",
                  precision,
                  "fp32 (the reference's values), auto, bf16 or fp16")
      ->check(CLI::IsMember({"auto", "fp32", "bf16", "fp16"}));
  app->add_option(
         "--batch_size", options.salad.batch_size, "Images per network pass")
      ->check(CLI::PositiveNumber);
  app->add_option("--num_threads",
                  options.salad.num_threads,
                  "CPU threads for libtorch (0: its default)")
      ->check(CLI::NonNegativeNumber);
  if (int rc = Parse(*app, argc, argv); rc >= 0) return rc;
  return RunGuarded("retrieve", [&] {
    options.image_path = image_path;
    options.output_path = output_path;
    options.descriptors_path = descriptors_path;
    options.salad.model_path = model_path;
    options.salad.model_config = model_config;
    options.salad.device = ParseComputeDevice(device);
    options.salad.precision = ParsePrecision(precision);
    const ImageNeighbors neighbors = RetrieveImages(options);
    if (output_path.empty()) std::cout << ImageNeighborsToJson(neighbors);
    return kExitOk;
  });
}

}  // namespace vggt_slam::cli
