// SAM 3's image + text detector with random weights (any config; default the
// released models/configs/sam3.json) on the CPU or the GPU: the latency of
// one query on one keyframe, by stage (image encoder = ViT + neck; text
// encoder; the rest of the detector = empty geometry prompt, fusion encoder,
// decoder, scoring and mask head), as wall clock and process CPU time,
// median of --repeats after one warm-up (none with --warmup 0, for slow
// cases such as bf16 without native bf16). The lifting and box fitting that
// `vggt-slam query` adds are timed by its e2e runs (docs/detection.md).
// Not a test; run by hand (benchmarks/README.md):
//
//   sam3_benchmark [--config models/configs/sam3.json]
//                  [--precision fp32|bf16] [--threads N] [--repeats 1]
//                  [--warmup 1] [--device cpu|cuda]
#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <cstdio>
#include <exception>
#include <optional>
#include <string>
#include <vector>

#include "pe_core_model.h"
#include "sam3_model.h"
#include "timing.h"
#include "torch_compat.h"
#include "torch_device.h"
#include "vggt_slam/nn/clip_tokenizer.h"
#include "weights.h"

namespace vggt_slam::nn {
namespace {

using bench::Median;
using bench::ParsePositive;
using bench::Timing;

int Main(int argc, char** argv) {
  std::string config_path = "models/configs/sam3.json";
  std::string precision = "fp32";
  std::string device = "cpu";
  int threads = 0, repeats = 1;
  bool warm_up = true;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--config") {
      config_path = value;
    } else if (flag == "--precision") {
      precision = value;
    } else if (flag == "--device") {
      device = value;
    } else if (flag == "--threads") {
      threads = ParsePositive(flag, value);
    } else if (flag == "--warmup" && (value == "0" || value == "1")) {
      warm_up = value == "1";
    } else if (flag == "--repeats") {
      repeats = ParsePositive(flag, value);
    } else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  if (argc % 2 == 0) {
    std::fprintf(stderr, "every flag needs a value\n");
    return 2;
  }
  if (threads > 0) at::set_num_threads(threads);
  const Sam3Config config = LoadSam3Config(config_path);
  const TorchPlacement placement =
      ResolvePlacement(ParseComputeDevice(device), ParsePrecision(precision));
  const bool cuda = placement.device == ComputeDevice::kCuda;
  KeepTensorBuffersOnHeap();
  const Sam3Model model(config);
  // As Sam3Detector places a checkpoint's tensors.
  InitRandomWeights(
      model.params(),
      1,
      0.1,
      PeCorePlacement(placement.compute_dtype, placement.torch_device));
  ClipTokenizerOptions tokenizer_options;
  tokenizer_options.context_length = config.text.context_length;
  const ClipTokenizer tokenizer(tokenizer_options);
  const std::vector<int64_t> ids = tokenizer.Tokenize("backpack");
  c10::InferenceMode guard;
  const int size = config.vision.image_size;
  const at::Tensor image =
      (at::rand({1, 3, size, size}) * 2 - 1).to(placement.torch_device);
  const at::Tensor tokens = at::tensor(ids, at::kLong)
                                .reshape({1, config.text.context_length})
                                .to(placement.torch_device);
  // On the GPU each timed call ends when the device has finished its work.
  const auto timed = [&](auto&& work) {
    return Median(
        repeats,
        [&] {
          work();
          if (cuda) SynchronizeCuda();
        },
        warm_up);
  };
  std::optional<Sam3Backbone> backbone;
  const Timing encode =
      timed([&] { backbone.emplace(model.EncodeImage(image)); });
  const Timing text = timed([&] { model.text()(tokens); });
  const Timing detect = timed([&] { model.Detect(*backbone, tokens); });
  std::printf(
      "%s, %s, %s, %d threads, %dx%d input, %d queries, median of %d\n"
      "  image encoder (ViT + neck): %.3f s wall, %.3f s CPU\n"
      "  text encoder (\"backpack\"):  %.3f s wall, %.3f s CPU\n"
      "  detector after the image encoder (text included): %.3f s wall, "
      "%.3f s CPU\n"
      "  query on one keyframe: %.3f s wall, %.3f s CPU\n",
      config.name.c_str(),
      cuda ? "CUDA" : "CPU",
      PrecisionName(placement.precision),
      at::get_num_threads(),
      size,
      size,
      config.detector.num_queries,
      repeats,
      encode.wall,
      encode.cpu,
      text.wall,
      text.cpu,
      detect.wall,
      detect.cpu,
      encode.wall + detect.wall,
      encode.cpu + detect.cpu);
  return 0;
}

}  // namespace
}  // namespace vggt_slam::nn

int main(int argc, char** argv) {
  try {
    return vggt_slam::nn::Main(argc, argv);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "sam3_benchmark: %s\n", error.what());
    return 1;
  }
}
