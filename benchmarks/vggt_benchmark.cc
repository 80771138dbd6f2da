// Full-size VGGT-1B (random weights) on this machine: latency of the
// aggregator, the camera head and the depth head, peak resident memory, and
// the achieved GFLOP/s as a fraction of the matmul peak measured in the same
// run. Not a test; run by hand (see benchmarks/README.md):
//
//   vggt_benchmark [--frames 2,4,8] [--precisions bf16,bf16-heads,fp32]
//                  [--height 294] [--width 518] [--threads N]
//                  [--device cpu|cuda]
//
// Precisions: fp32; bf16 = aggregator in bf16, heads in fp32 (the reference's
// autocast policy and the library default); bf16-heads = heads in bf16 too.
// Every (precision, frames) case runs in a fresh child process (this binary
// re-executed with --case) so that its peak RSS is its own. Times are given
// as wall clock and as process CPU time: on a shared machine the CPU times
// (and the GFLOP per CPU-second against the matmul peak, also measured in CPU
// time) are the load-independent numbers.
//
// --device cuda builds the model once per precision on the GPU, runs one
// warm-up pass, then every frame count in the same process: times are taken
// between device synchronisations, memory is the CUDA allocator's peak per
// case (scripts/gpu_check.sh).
#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "timing.h"
#include "vggt_model.h"
#include "vggt_slam/nn/precision.h"
#include "vggt_slam/util/string.h"
#include "weights.h"

namespace vggt_slam::nn {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// Wall and CPU seconds since construction.
struct Stopwatch {
  Clock::time_point wall = Clock::now();
  double cpu = bench::CpuSeconds();
  double Wall() const { return Seconds(wall); }
  double Cpu() const { return bench::CpuSeconds() - cpu; }
};

double PeakRssGiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / (1024.0 * 1024.0);  // ru_maxrss is in KiB
}

// GFLOP per wall second and per CPU second of an (m x k) @ (k x n) matmul
// in `dtype`, best of a few runs.
std::pair<double, double> MatmulPeak(at::ScalarType dtype) {
  c10::InferenceMode guard;
  const int64_t m = 2048, k = 1024, n = 4096;  // an MLP-like shape
  const at::Tensor a = at::randn({m, k}).to(dtype);
  const at::Tensor b = at::randn({k, n}).to(dtype);
  at::matmul(a, b);
  double best_wall = 0, best_cpu = 0;
  for (int i = 0; i < 3; ++i) {
    const Stopwatch watch;
    at::matmul(a, b);
    best_wall = std::max(best_wall, 2.0 * m * k * n / watch.Wall() / 1e9);
    best_cpu = std::max(best_cpu, 2.0 * m * k * n / watch.Cpu() / 1e9);
  }
  return {best_wall, best_cpu};
}

// Multiply-adds x 2 of the model for S frames of height x width pixels.
struct Flops {
  double aggregator = 0, camera = 0, depth = 0;
};

double BlockFlops(double tokens, double dim, double mlp_ratio) {
  // qkv + proj + fc1 + fc2 (attention products are counted separately).
  return 2.0 * tokens * dim * dim * (3 + 1 + 2 * mlp_ratio);
}

Flops CountFlops(const VggtConfig& c, int frames, int height, int width) {
  Flops f;
  const double h = height / 14, w = width / 14;
  const double patches = h * w;
  const double dim = c.aggregator.embed_dim;
  const double tokens = patches + 1 + c.patch_embed.num_register_tokens;
  const double agg_tokens = patches + 1 + c.aggregator.num_register_tokens;
  // DINO: patch embedding, blocks, attention within a frame.
  f.aggregator += frames * 2.0 * patches * dim * 3 * 14 * 14;
  f.aggregator += c.patch_embed.depth * frames *
                  (BlockFlops(tokens, dim, 4) + 4.0 * tokens * tokens * dim);
  // Frame blocks attend within a frame, global blocks across all frames.
  const double all = frames * agg_tokens;
  f.aggregator +=
      c.aggregator.depth *
      (2 * frames * BlockFlops(agg_tokens, dim, 4) +
       frames * 4.0 * agg_tokens * agg_tokens * dim + 4.0 * all * all * dim);
  const double d2 = 2 * dim;
  f.camera = c.camera_head.num_iterations *
             (c.camera_head.trunk_depth *
                  (BlockFlops(frames, d2, 4) + 4.0 * frames * frames * d2) +
              2.0 * frames * d2 * 3 * d2 + 2.0 * frames * d2 * (d2 / 2));
  // DPT depth head, conv by conv (2 * outputs * inputs * taps).
  const auto& oc = c.depth_head.out_channels;
  const double F = c.depth_head.features;
  const double r1 = 16 * patches, r2 = 4 * patches, r3 = patches,
               r4 = std::ceil(h / 2) * std::ceil(w / 2);
  double dpt = 0;
  for (int i = 0; i < 4; ++i) dpt += 2.0 * patches * d2 * oc[i];
  dpt += 2.0 * patches * oc[0] * oc[0] * 16 +
         2.0 * patches * oc[1] * oc[1] * 4 + 2.0 * r4 * oc[3] * oc[3] * 9;
  dpt += 2.0 * 9 * F * (r1 * oc[0] + r2 * oc[1] + r3 * oc[2] + r4 * oc[3]);
  const double rcu = 2 * 2.0 * F * F * 9;      // two 3x3 convs
  dpt += rcu * r4 + 2.0 * r3 * F * F;          // refinenet4
  dpt += 2 * rcu * r3 + 2.0 * r2 * F * F;      // refinenet3
  dpt += 2 * rcu * r2 + 2.0 * r1 * F * F;      // refinenet2
  dpt += 2 * rcu * r1 + 2.0 * 4 * r1 * F * F;  // refinenet1 (x2 upsample)
  dpt += 2.0 * 4 * r1 * F * (F / 2) * 9;       // output_conv1
  dpt += 2.0 * height * width * ((F / 2) * 32 * 9 + 32 * 2);
  f.depth = frames * dpt;
  return f;
}

// VGGT-1B without the point head (VGGT-SLAM uses depth only), random
// weights in `precision` on `device`.
std::unique_ptr<VggtModel> MakeModel(const std::string& precision,
                                     at::Device device) {
  const bool low = precision != "fp32";
  const bool heads_low = precision == "bf16-heads";
  const at::ScalarType dtype = low ? at::kBFloat16 : at::kFloat;
  VggtConfig config;
  config.point_head.enabled = false;
  auto model = std::make_unique<VggtModel>(config);
  InitRandomWeights(model->params(), 1, 0.01, [&](const ParamSlot& slot) {
    const bool aggregator = StartsWith(slot.name, "aggregator.");
    const bool in_dtype = slot.low_precision_ok && (aggregator || heads_low);
    return Placement{in_dtype ? dtype : at::kFloat, device};
  });
  return model;
}

int RunCase(const std::string& precision, int frames, int height, int width) {
  const Stopwatch build;
  const std::unique_ptr<VggtModel> owned = MakeModel(precision, at::kCPU);
  const VggtModel& model = *owned;
  const VggtConfig& config = model.config();
  const double build_s = build.Wall();
  c10::InferenceMode guard;
  const at::Tensor images = at::rand({1, frames, 3, height, width},
                                     at::TensorOptions().dtype(at::kFloat));
  AggregatorRun run;
  run.keep_layers = {4, 11, 17, 23};
  const Stopwatch aggregator;
  const AggregatorOutput tokens = model.aggregator().Forward(images, run);
  const double aggregator_s = aggregator.Wall(),
               aggregator_cpu = aggregator.Cpu();
  const Stopwatch camera;
  model.camera_head()->Forward(tokens.layers[23]);
  const double camera_s = camera.Wall(), camera_cpu = camera.Cpu();
  const Stopwatch depth;
  const DptOutput out =
      model.depth_head()->Forward(tokens.layers, height, width, 5, 8);
  const double depth_s = depth.Wall(), depth_cpu = depth.Cpu();
  const bool finite = at::isfinite(out.values).all().item<bool>();
  const Flops flops = CountFlops(config, frames, height, width);
  std::printf(
      "RESULT %s %d %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.1f %.1f %.1f "
      "%d\n",
      precision.c_str(),
      frames,
      build_s,
      aggregator_s,
      aggregator_cpu,
      camera_s,
      camera_cpu,
      depth_s,
      depth_cpu,
      PeakRssGiB(),
      flops.aggregator / 1e9,
      flops.camera / 1e9,
      flops.depth / 1e9,
      finite ? 1 : 0);
  return 0;
}

std::vector<std::string> Names(const std::string& list) {
  std::vector<std::string> out;
  for (const std::string& item : Split(list, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// Milliseconds of `work` on the GPU, between device synchronisations.
template <typename Work>
double CudaMilliseconds(Work&& work) {
  SynchronizeCuda();
  const Clock::time_point start = Clock::now();
  work();
  SynchronizeCuda();
  return 1e3 * Seconds(start);
}

int RunOnCuda(const std::vector<std::string>& precisions,
              const std::vector<std::string>& frame_counts,
              int height,
              int width) {
  if (!at::hasCUDA()) {
    std::cerr << "--device cuda: no CUDA device is visible ("
              << TorchBuildDescription() << ")\n";
    return 1;
  }
  std::printf("VGGT-1B (random weights, no point head), %dx%d, CUDA, %s\n",
              width,
              height,
              TorchBuildDescription().c_str());
  std::printf("%-10s %3s %9s %8s %9s %9s %8s %9s\n",
              "precision",
              "S",
              "aggr_ms",
              "cam_ms",
              "depth_ms",
              "total_ms",
              "frames/s",
              "peak_GiB");
  const at::Device cuda(at::kCUDA);
  for (const std::string& precision : precisions) {
    const std::unique_ptr<VggtModel> model = MakeModel(precision, cuda);
    c10::InferenceMode guard;
    auto forward = [&](int frames, double* aggr, double* cam, double* dpt) {
      const at::Tensor images = at::rand({1, frames, 3, height, width},
                                         at::TensorOptions().device(cuda));
      AggregatorRun run;
      run.keep_layers = {4, 11, 17, 23};
      AggregatorOutput tokens;
      *aggr = CudaMilliseconds(
          [&] { tokens = model->aggregator().Forward(images, run); });
      *cam = CudaMilliseconds(
          [&] { model->camera_head()->Forward(tokens.layers[23]); });
      DptOutput out;
      *dpt = CudaMilliseconds([&] {
        out = model->depth_head()->Forward(tokens.layers, height, width, 5, 8);
      });
      return at::isfinite(out.values).all().item<bool>();
    };
    double aggr = 0, cam = 0, dpt = 0;
    forward(2, &aggr, &cam, &dpt);  // warm-up: kernels, allocator pools
    for (const std::string& f : frame_counts) {
      const int frames = std::stoi(f);
      ResetPeakCudaMemory();
      bool finite = false;
      try {
        finite = forward(frames, &aggr, &cam, &dpt);
      } catch (const std::exception& e) {
        std::printf("%-10s %3d failed: %s\n",
                    precision.c_str(),
                    frames,
                    std::string(e.what()).substr(0, 200).c_str());
        continue;
      }
      const double total = aggr + cam + dpt;
      std::printf("%-10s %3d %9.1f %8.1f %9.1f %9.1f %8.1f %9.2f%s\n",
                  precision.c_str(),
                  frames,
                  aggr,
                  cam,
                  dpt,
                  total,
                  1e3 * frames / total,
                  PeakCudaMemoryBytes() / double(1 << 30),
                  finite ? "" : "  (non-finite depth)");
      std::fflush(stdout);
    }
  }
  return 0;
}

int Main(int argc, char** argv) {
  std::string frames_list = "2,4,8", precisions = "bf16,bf16-heads,fp32";
  std::string device = "cpu";
  int height = 294, width = 518, threads = 0;
  std::string case_precision;
  int case_frames = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--frames")
      frames_list = value;
    else if (flag == "--precisions")
      precisions = value;
    else if (flag == "--height")
      height = std::stoi(value);
    else if (flag == "--width")
      width = std::stoi(value);
    else if (flag == "--threads")
      threads = std::stoi(value);
    else if (flag == "--device")
      device = value;
    else if (flag == "--case")
      case_precision = value;
    else if (flag == "--case_frames")
      case_frames = std::stoi(value);
    else {
      std::cerr << "unknown flag " << flag << "\n";
      return 2;
    }
  }
  if (threads > 0) at::set_num_threads(threads);
  KeepTensorBuffersOnHeap();  // as VggtPredictor does
  if (!case_precision.empty()) {
    return RunCase(case_precision, case_frames, height, width);
  }
  if (device == "cuda") {
    return RunOnCuda(Names(precisions), Names(frames_list), height, width);
  }
  if (device != "cpu") {
    std::cerr << "--device " << device << ": use cpu or cuda\n";
    return 2;
  }
  const CpuFeatures cpu = DetectCpuFeatures();
  double load[3] = {0, 0, 0};
  getloadavg(load, 3);
  std::printf(
      "VGGT-1B (random weights, no point head), %dx%d, %d libtorch "
      "thread(s), CPU avx512_bf16=%d amx_bf16=%d, load average %.1f "
      "at start\n",
      width,
      height,
      at::get_num_threads(),
      cpu.avx512_bf16,
      cpu.amx_bf16,
      load[0]);
  const auto [fp32_wall, fp32_cpu] = MatmulPeak(at::kFloat);
  const auto [bf16_wall, bf16_cpu] = MatmulPeak(at::kBFloat16);
  std::printf(
      "matmul peak (2048x1024 @ 1024x4096), GFLOP per wall / CPU "
      "second: fp32 %.1f / %.1f, bf16 %.1f / %.1f\n",
      fp32_wall,
      fp32_cpu,
      bf16_wall,
      bf16_cpu);
  std::printf("%-10s %2s %7s %15s %13s %15s %7s %9s %9s %9s\n",
              "precision",
              "S",
              "init_s",
              "aggr_s wall/cpu",
              "cam_s w/cpu",
              "depth_s w/cpu",
              "rss_GiB",
              "aggr_GF/s",
              "aggr_peak",
              "dpt_GF/s");
  for (const std::string& precision : Names(precisions)) {
    for (const std::string& f : Names(frames_list)) {
      std::ostringstream command;
      command << "/proc/" << getpid() << "/exe --case " << precision
              << " --case_frames " << f << " --height " << height << " --width "
              << width << " --threads " << at::get_num_threads();
      FILE* child = popen(command.str().c_str(), "r");
      if (!child) return 1;
      char line[512];
      std::string result;
      while (std::fgets(line, sizeof(line), child)) {
        if (std::string(line).rfind("RESULT ", 0) == 0) result = line;
      }
      pclose(child);
      char prec[16];
      int frames = 0, finite = 0;
      double build_s, aggr_s, aggr_cpu, cam_s, cam_cpu, depth_s, depth_cpu, rss,
          aggr_gf, cam_gf, depth_gf;
      if (std::sscanf(result.c_str(),
                      "RESULT %15s %d %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf "
                      "%lf %d",
                      prec,
                      &frames,
                      &build_s,
                      &aggr_s,
                      &aggr_cpu,
                      &cam_s,
                      &cam_cpu,
                      &depth_s,
                      &depth_cpu,
                      &rss,
                      &aggr_gf,
                      &cam_gf,
                      &depth_gf,
                      &finite) != 14) {
        std::printf("%-10s %2s failed\n", precision.c_str(), f.c_str());
        continue;
      }
      // Per CPU second against the CPU-time matmul peak: load-independent.
      const double achieved = aggr_gf / aggr_cpu;
      const double peak = precision == "fp32" ? fp32_cpu : bf16_cpu;
      std::printf(
          "%-10s %2d %7.1f %7.1f/%-7.1f %6.2f/%-6.2f %7.1f/%-7.1f "
          "%7.2f %9.1f %8.0f%% %9.1f%s\n",
          prec,
          frames,
          build_s,
          aggr_s,
          aggr_cpu,
          cam_s,
          cam_cpu,
          depth_s,
          depth_cpu,
          rss,
          achieved,
          100.0 * achieved / peak,
          depth_gf / depth_cpu,
          finite ? "" : "  (non-finite depth)");
      std::fflush(stdout);
    }
  }
  std::printf(
      "FLOP counts (multiply-add = 2) per case are analytic: "
      "aggregator incl. attention products, camera head, DPT convs\n");
  return 0;
}

}  // namespace
}  // namespace vggt_slam::nn

int main(int argc, char** argv) { return vggt_slam::nn::Main(argc, argv); }
