// PE-Core CLIP with random weights (any config; default PE-Core-L14-336) on
// this machine: image-embedding time per keyframe (preprocessed input, batch
// of --images) and text-embedding latency (tokenizer + text tower, one text),
// as wall clock and process CPU time, median of --repeats; outside nn-only
// builds also the ranking of `vggt-slam query` (pipeline/query.h) over
// --keyframes unit embeddings. Not a test; run by hand (benchmarks/README.md):
//
//   pe_core_benchmark [--config models/configs/pe-core-l14-336.json]
//                     [--threads N] [--images 8] [--repeats 3]
//                     [--precision fp32|bf16] [--keyframes 1000]
#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <optional>
#include <string>
#include <vector>

#include "pe_core_model.h"
#include "torch_device.h"
#include "vggt_slam/nn/clip_tokenizer.h"
#include "vggt_slam/util/string.h"
#include "weights.h"
#ifdef VGGT_SLAM_BENCHMARK_QUERY
#include "vggt_slam/pipeline/query.h"
#endif

namespace vggt_slam::nn {
namespace {

using Clock = std::chrono::steady_clock;

double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

struct Timing {
  double wall = 0, cpu = 0;
};

// Median wall and CPU seconds of `repeats` calls of f (after one warm-up).
template <typename F>
Timing Median(int repeats, F&& f) {
  f();
  std::vector<double> wall, cpu;
  for (int i = 0; i < repeats; ++i) {
    const auto start = Clock::now();
    const double cpu_start = CpuSeconds();
    f();
    wall.push_back(std::chrono::duration<double>(Clock::now() - start).count());
    cpu.push_back(CpuSeconds() - cpu_start);
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

int ParsePositive(const std::string& flag, const std::string& value) {
  const std::optional<long long> parsed = ParseInt(value);
  if (!parsed || *parsed < 1) {
    std::fprintf(stderr, "%s must be a positive integer\n", flag.c_str());
    std::exit(2);
  }
  return static_cast<int>(*parsed);
}

int Main(int argc, char** argv) {
  std::string config_path = "models/configs/pe-core-l14-336.json";
  std::string precision = "fp32";
  int threads = 0, images = 8, repeats = 3, keyframes = 1000;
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
    } else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  if (threads > 0) at::set_num_threads(threads);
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
  const Timing text = Median(repeats, [&] {
    const std::vector<int64_t> ids =
        tokenizer.Tokenize("a photo of a red backpack on the desk");
    model.EncodeTokens(
        at::tensor(ids, at::kLong).reshape({1, config.text.context_length}));
  });
  const Timing tokenize = Median(repeats, [&] {
    tokenizer.Tokenize("a photo of a red backpack on the desk");
  });
  std::printf(
      "%s, %s, %d threads, %dx%d input, batch %d, median of %d\n"
      "  image embedding per keyframe: %.3f s wall, %.3f s CPU\n"
      "  text embedding (1 text):      %.3f s wall, %.3f s CPU "
      "(tokenizer %.2f ms)\n",
      config.name.c_str(),
      PrecisionName(placement.precision),
      at::get_num_threads(),
      size,
      size,
      images,
      repeats,
      image.wall / images,
      image.cpu / images,
      text.wall,
      text.cpu,
      tokenize.wall * 1e3);
#ifdef VGGT_SLAM_BENCHMARK_QUERY
  // What a query adds to the text embedding once the model is loaded.
  DescriptorMatrix embeddings =
      DescriptorMatrix::Random(keyframes, config.embedding_dim());
  embeddings.rowwise().normalize();
  std::vector<float> query(embeddings.row(0).data(),
                           embeddings.row(0).data() + embeddings.cols());
  const Timing rank =
      Median(repeats, [&] { RankByCosine(embeddings, query, 5); });
  std::printf(
      "  ranking %d keyframes (top 5):  %.3f ms wall; query = text + "
      "ranking: %.3f s wall\n",
      keyframes,
      rank.wall * 1e3,
      text.wall + rank.wall);
#else
  (void)keyframes;
#endif
  return 0;
}

}  // namespace
}  // namespace vggt_slam::nn

int main(int argc, char** argv) { return vggt_slam::nn::Main(argc, argv); }
