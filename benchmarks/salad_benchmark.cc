// SALAD descriptor throughput on this CPU: the released configuration
// (DINOv2 ViT-B/14 + SALAD, 8448-d) with random weights at 224 x 224, in
// fp32 and bf16 (Linear/1x1-conv weights in bf16, as SaladPredictor places
// them), for a few batch sizes; plus the input transform (Pillow bilinear
// resize of a 640 x 480 image and normalisation). Run by hand:
//
//   salad_benchmark [--benchmark_filter=...] [--threads N]
//
// items_per_second is images per second. The load average at start is
// printed in the context: the machine is shared, so compare cases of one run.
#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>
#include <c10/core/InferenceMode.h>

#include <cstring>
#include <fstream>
#include <memory>
#include <string>

#include "salad_model.h"
#include "vggt_slam/nn/salad.h"

namespace vggt_slam::nn {
namespace {

const SaladModel& Model(at::ScalarType dtype) {
  // One model per dtype, built on first use (random weights take a while).
  static std::unique_ptr<SaladModel> models[2];
  std::unique_ptr<SaladModel>& model = models[dtype == at::kBFloat16];
  if (!model) {
    model = std::make_unique<SaladModel>(SaladConfig{});
    InitRandomWeights(model->params(), 7, 1.0, SaladPlacement(dtype, at::kCPU));
  }
  return *model;
}

void BM_SaladDescriptors(benchmark::State& state, at::ScalarType dtype) {
  c10::InferenceMode guard;
  const SaladModel& model = Model(dtype);
  const int64_t batch = state.range(0);
  const at::Tensor images = at::randn({batch, 3, 224, 224});
  model.Forward(images);  // warm-up (oneDNN primitive creation)
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.Forward(images).data_ptr());
  }
  state.SetItemsProcessed(state.iterations() * batch);
}

void BM_SaladPreprocess(benchmark::State& state) {
  ImageU8 image(640, 480, 3);
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    image.pixels[i] = static_cast<uint8_t>((i * 37 + i / 640) % 256);
  }
  for (auto _ : state) {
    benchmark::DoNotOptimize(SaladPreprocess({image}, 224, 224).pixels.data());
  }
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK_CAPTURE(BM_SaladDescriptors, fp32, at::kFloat)
    ->Arg(1)
    ->Arg(8)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(5.0);
BENCHMARK_CAPTURE(BM_SaladDescriptors, bf16, at::kBFloat16)
    ->Arg(1)
    ->Arg(8)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(5.0);
BENCHMARK(BM_SaladPreprocess)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vggt_slam::nn

int main(int argc, char** argv) {
  // --threads N (ours) before Google Benchmark sees the flags.
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--threads") == 0) {
      at::set_num_threads(std::stoi(argv[i + 1]));
      for (int j = i; j + 2 <= argc; ++j) argv[j] = argv[j + 2];
      argc -= 2;
      break;
    }
  }
  std::ifstream loadavg("/proc/loadavg");
  std::string load;
  std::getline(loadavg, load);
  benchmark::AddCustomContext("loadavg", load);
  benchmark::AddCustomContext("torch_threads",
                              std::to_string(at::get_num_threads()));
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
