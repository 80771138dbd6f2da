// Export time and output sizes for a long run: 1,000 keyframes in VGGT's
// 518 x 392 grid (synthetic: a camera sliding along a wall with a floor).
// Baseline in the same run: writing the same number of bytes with a plain
// ofstream, so that the export's cost can be read as a ratio to raw I/O.
// Times are wall-clock (the export is I/O bound) and include making each
// keyframe's maps when the export asks for them (a few ms, as a long run
// reads them from its cache). peak_rss_MiB is the process's peak so far:
// run one benchmark per process to compare lengths
// (benchmarks/export_memory_benchmark.sh).
//
//   build-*/benchmarks/export_benchmark [--keyframes=N]
//   [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "vggt_slam/io/export.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/process.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

int g_num_keyframes = 1000;

constexpr int kWidth = 518;
constexpr int kHeight = 392;

// Camera i slides 2 cm to the right per keyframe, looking at a wall 3 m
// away with a floor 1.4 m below; depth is cast exactly.
ExportCamera SyntheticCamera(int index) {
  ExportCamera camera;
  camera.image_name = "images/" + std::to_string(100000 + index) + ".jpg";
  camera.timestamp_s = 0.1 * index;
  camera.original_width = 640;
  camera.original_height = 480;
  camera.world_from_cam.translation() = Eigen::Vector3d(0.02 * index, 0, 0);
  camera.intrinsics << 400, 0, 259, 0, 400, 196, 0, 0, 1;
  camera.confidence_threshold = 1.0f;
  return camera;
}

ExportMaps SyntheticMaps(int index) {
  ExportMaps frame;
  frame.depth.resize(kHeight, kWidth);
  frame.confidence.resize(kHeight, kWidth);
  frame.rgb.resize(static_cast<size_t>(kWidth) * kHeight * 3);
  for (int row = 0; row < kHeight; ++row) {
    const double ray_y = (row - 196.0) / 400.0;
    for (int col = 0; col < kWidth; ++col) {
      const double ray_x = (col - 259.0) / 400.0;
      double depth = 3.0;
      if (ray_y > 0 && 1.4 / ray_y < depth) depth = 1.4 / ray_y;
      frame.depth(row, col) = static_cast<float>(depth);
      // Every 50th pixel column is below the threshold, as a network's
      // uncertain pixels would be.
      frame.confidence(row, col) = col % 50 == 0 ? 0.5f : 2.0f;
      const double world_x = 0.02 * index + depth * ray_x;
      const bool square = (static_cast<long>(std::floor(world_x * 10)) +
                           static_cast<long>(std::floor(depth * ray_y * 10))) %
                              2 ==
                          0;
      uint8_t* rgb = &frame.rgb[(static_cast<size_t>(row) * kWidth + col) * 3];
      rgb[0] = square ? 220 : 30;
      rgb[1] = static_cast<uint8_t>(row % 256);
      rgb[2] = square ? 40 : 200;
    }
  }
  return frame;
}

const ExportInput& Input() {
  static const ExportInput input = [] {
    ExportInput result;
    for (int i = 0; i < g_num_keyframes; ++i) {
      result.cameras.push_back(SyntheticCamera(i));
    }
    result.load_maps = [](size_t i) {
      return SyntheticMaps(static_cast<int>(i));
    };
    return result;
  }();
  return input;
}

uint64_t FolderBytes(const fs::path& path) {
  if (!fs::exists(path)) return 0;
  if (fs::is_regular_file(path)) return fs::file_size(path);
  uint64_t bytes = 0;
  for (const auto& entry : fs::recursive_directory_iterator(path)) {
    if (entry.is_regular_file()) bytes += entry.file_size();
  }
  return bytes;
}

fs::path ScratchDir(const std::string& label) {
  const fs::path dir =
      fs::temp_directory_path() / ("vggt_slam_export_benchmark_" + label);
  fs::remove_all(dir);
  return dir;
}

void RunExport(benchmark::State& state,
               const ExportOptions& options,
               const std::string& label) {
  const ExportInput& input = Input();
  const fs::path output = ScratchDir(label);
  ExportSummary summary;
  for (auto _ : state) {
    state.PauseTiming();
    fs::remove_all(output);
    state.ResumeTiming();
    summary = Export(input, options, output);
  }
  const double mb = 1.0 / (1024.0 * 1024.0);
  state.counters["keyframes"] = static_cast<double>(input.cameras.size());
  state.counters["sparse_points"] = static_cast<double>(summary.num_points3D);
  state.counters["mean_track"] = summary.mean_track_length;
  state.counters["dense_points"] =
      static_cast<double>(summary.num_dense_points);
  state.counters["sparse_MiB"] = FolderBytes(summary.sparse_path) * mb;
  state.counters["ply_MiB"] = FolderBytes(summary.dense_ply_path) * mb;
  state.counters["mvs_MiB"] = FolderBytes(output / "mvs") * mb;
  state.counters["total_MiB"] = FolderBytes(output) * mb;
  state.counters["written_MiB_per_s"] = benchmark::Counter(
      FolderBytes(output) * mb, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["peak_rss_MiB"] = static_cast<double>(PeakRssBytes()) * mb;
  fs::remove_all(output);
}

void BM_ExportDefaults(benchmark::State& state) {
  RunExport(state, ExportOptions(), "defaults");
}

void BM_ExportText(benchmark::State& state) {
  ExportOptions options;
  options.output_type = ColmapFormat::kText;
  RunExport(state, options, "text");
}

void BM_ExportVoxel2cm(benchmark::State& state) {
  ExportOptions options;
  options.voxel_size = 0.02;
  RunExport(state, options, "voxel");
}

void BM_ExportWithMvs(benchmark::State& state) {
  ExportOptions options;
  options.export_mvs = true;
  RunExport(state, options, "mvs");
}

// Baseline: the defaults' byte count (sparse model + PLY at 19 bytes a
// point) written in 1 MiB blocks with a plain ofstream.
void BM_RawWriteBaseline(benchmark::State& state) {
  size_t confident = 0;
  for (size_t i = 0; i < Input().cameras.size(); ++i) {
    confident += (Input().load_maps(i).confidence.array() >
                  Input().cameras[i].confidence_threshold)
                     .count();
  }
  const uint64_t bytes = confident * 19;
  const fs::path dir = ScratchDir("raw");
  fs::create_directories(dir);
  const std::string block(1 << 20, 'x');
  for (auto _ : state) {
    std::ofstream out(dir / "raw.bin", std::ios::binary | std::ios::trunc);
    for (uint64_t written = 0; written < bytes; written += block.size()) {
      out.write(block.data(),
                static_cast<std::streamsize>(
                    std::min<uint64_t>(block.size(), bytes - written)));
    }
    out.flush();
  }
  state.counters["total_MiB"] = bytes / (1024.0 * 1024.0);
  fs::remove_all(dir);
}

BENCHMARK(BM_RawWriteBaseline)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
BENCHMARK(BM_ExportDefaults)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
BENCHMARK(BM_ExportText)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
BENCHMARK(BM_ExportVoxel2cm)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
BENCHMARK(BM_ExportWithMvs)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

}  // namespace
}  // namespace vggt_slam

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--keyframes=", 12) == 0) {
      vggt_slam::g_num_keyframes = std::atoi(argv[i] + 12);
    }
  }
  vggt_slam::SetLogLevel(vggt_slam::LogLevel::kQuiet);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
