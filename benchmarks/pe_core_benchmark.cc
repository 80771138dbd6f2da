// PE-Core CLIP with random weights (any config; default PE-Core-L14-336) on
// this machine: image-embedding time per keyframe (preprocessed input, batch
// of --images) and text-embedding latency (tokenizer + text tower) of a short,
// a 10-word and an over-long text, as wall clock and process CPU time, median
// of --repeats; outside nn-only builds also the ranking of `vggt-slam query`
// (pipeline/query.h) over --keyframes unit embeddings.
//
// --submap_frames S > 0 first runs VGGT-1B (random weights, fp32, no point
// head, as reconstruct runs it) once on S frames of --submap_width x
// --submap_height, then embeds the submap's S - 1 new keyframes in batches of
// --images, in this process: the embeddings' share of a reconstruct run.
// Not a test; run by hand (benchmarks/README.md):
//
//   pe_core_benchmark [--config models/configs/pe-core-l14-336.json]
//                     [--threads N] [--images 8] [--repeats 3]
//                     [--precision fp32|bf16] [--keyframes 1000]
//                     [--submap_frames 0] [--submap_width 518]
//                     [--submap_height 392]
#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "pe_core_model.h"
#include "timing.h"
#include "torch_compat.h"
#include "torch_device.h"
#include "vggt_model.h"
#include "vggt_slam/nn/clip_tokenizer.h"
#include "weights.h"
#ifdef VGGT_SLAM_BENCHMARK_QUERY
#include "vggt_slam/pipeline/query.h"
#endif

namespace vggt_slam::nn {
namespace {

using bench::Median;
using bench::Once;
using bench::ParsePositive;
using bench::Timing;

// A one-word query, a 10-word sentence and a text of about 70 tokens (cut to
// the context length): the text tower runs up to each one's end token.
const char* const kTexts[] = {
    "backpack",
    "a red backpack on the wooden desk near the window",
    "a small red and black hiking backpack with two side pockets, a water "
    "bottle and a folded rain jacket strapped to the front, leaning against "
    "the leg of an old wooden desk in a bright office next to a tall window, "
    "with a laptop, a coffee mug, scattered papers and a green desk lamp on "
    "top of the desk, under a shelf",
};

// VGGT-1B's network time for one submap of `frames` frames as reconstruct
// runs it (VggtPredictor: aggregator, camera head, depth head in chunks of
// 8 frames; fp32, random weights).
Timing SubmapNetworkTime(int frames, int height, int width) {
  KeepTensorBuffersOnHeap();  // as VggtPredictor does
  VggtConfig config;          // the built-in VGGT-1B
  config.point_head.enabled = false;
  const VggtModel model(config);
  InitRandomWeights(model.params(), 1, 0.01, [](const ParamSlot&) {
    return Placement{at::kFloat, at::kCPU};
  });
  c10::InferenceMode guard;
  const at::Tensor images = at::rand({1, frames, 3, height, width});
  return Once([&] { model.Forward(images, VggtRun{}); });
}

int Main(int argc, char** argv) {
  std::string config_path = "models/configs/pe-core-l14-336.json";
  std::string precision = "fp32";
  int threads = 0, images = 8, repeats = 3, keyframes = 1000;
  int submap_frames = 0, submap_width = 518, submap_height = 392;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--config") {
      config_path = value;
    } else if (flag == "--threads") {
      threads = ParsePositive(flag, value);
    } else if (flag == "--images") {
      images = ParsePositive(flag, value);
    } else if (flag == "--repeats") {
      repeats = ParsePositive(flag, value);
    } else if (flag == "--keyframes") {
      keyframes = ParsePositive(flag, value);
    } else if (flag == "--precision") {
      precision = value;
    } else if (flag == "--submap_frames") {
      submap_frames = ParsePositive(flag, value);
    } else if (flag == "--submap_width") {
      submap_width = ParsePositive(flag, value);
    } else if (flag == "--submap_height") {
      submap_height = ParsePositive(flag, value);
    } else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  if (submap_frames == 1) {
    std::fprintf(stderr, "--submap_frames needs 2 or more frames\n");
    return 2;
  }
  if (threads > 0) at::set_num_threads(threads);
  Timing network;
  if (submap_frames > 0) {
    network = SubmapNetworkTime(submap_frames, submap_height, submap_width);
  }
  const PeCoreConfig config = LoadPeCoreConfig(config_path);
  const TorchPlacement placement =
      ResolvePlacement(ComputeDevice::kCpu, ParsePrecision(precision));
  const PeCoreModel model(config);
  InitRandomWeights(model.params(),
                    1,
                    1.0,
                    PeCorePlacement(placement.compute_dtype, at::kCPU));
  ClipTokenizerOptions tokenizer_options;
  tokenizer_options.context_length = config.text.context_length;
  const ClipTokenizer tokenizer(tokenizer_options);
  c10::InferenceMode guard;
  const int size = config.vision.image_size;
  const at::Tensor batch = at::rand({images, 3, size, size}) * 2 - 1;
  const Timing image = Median(repeats, [&] { model.EncodeImages(batch); });
  std::printf(
      "%s, %s, %d threads, %dx%d input, batch %d, median of %d\n"
      "  image embedding per keyframe: %.3f s wall, %.3f s CPU\n",
      config.name.c_str(),
      PrecisionName(placement.precision),
      at::get_num_threads(),
      size,
      size,
      images,
      repeats,
      image.wall / images,
      image.cpu / images);
#ifdef VGGT_SLAM_BENCHMARK_QUERY
  // What a query adds to the text embedding once the model is loaded.
  DescriptorMatrix embeddings =
      DescriptorMatrix::Random(keyframes, config.embedding_dim());
  embeddings.rowwise().normalize();
  std::vector<float> query(embeddings.row(0).data(),
                           embeddings.row(0).data() + embeddings.cols());
  const Timing rank =
      Median(repeats, [&] { RankByCosine(embeddings, query, 5); });
  std::printf("  ranking %d keyframes (top 5): %.3f ms wall\n",
              keyframes,
              rank.wall * 1e3);
#else
  (void)keyframes;
  const Timing rank;
#endif
  for (const char* text : kTexts) {
    const Timing tokenize = Median(repeats, [&] { tokenizer.Tokenize(text); });
    const Timing embed = Median(repeats, [&] {
      const std::vector<int64_t> ids = tokenizer.Tokenize(text);
      model.EncodeTokens(
          at::tensor(ids, at::kLong).reshape({1, config.text.context_length}));
    });
    const int tokens = static_cast<int>(tokenizer.Encode(text).size()) + 2;
    std::printf(
        "  text of %d tokens (%d run): %.3f s wall, %.3f s CPU (tokenizer "
        "%.2f ms); query = text + ranking: %.3f s wall\n",
        tokens,
        std::min(tokens, config.text.context_length),
        embed.wall,
        embed.cpu,
        tokenize.wall * 1e3,
        embed.wall + rank.wall);
  }
  if (submap_frames > 0) {
    // The submap's new keyframes (all but the overlap frame), in batches.
    const int new_keyframes = submap_frames - 1;
    const Timing embed = Once([&] {
      for (int begin = 0; begin < new_keyframes; begin += images) {
        const int count = std::min(images, new_keyframes - begin);
        model.EncodeImages(batch.narrow(0, 0, count));
      }
    });
    std::printf(
        "VGGT-1B fp32 submap of %d frames at %dx%d: %.1f s wall, %.1f s CPU\n"
        "  embedding its %d new keyframes (batches of %d): %.1f s wall, %.1f "
        "s CPU = %.1f %% of the network's CPU time (%.1f %% wall)\n",
        submap_frames,
        submap_width,
        submap_height,
        network.wall,
        network.cpu,
        new_keyframes,
        images,
        embed.wall,
        embed.cpu,
        100.0 * embed.cpu / network.cpu,
        100.0 * embed.wall / network.wall);
  }
  return 0;
}

}  // namespace
}  // namespace vggt_slam::nn

int main(int argc, char** argv) { return vggt_slam::nn::Main(argc, argv); }
