// Loop verification per loop pair through the pipeline's VGGT predictor
// (METHOD.md §5), before and after issue 11:
//   two passes: MatchScore (the aggregator up to the match block) and, for an
//               accepted pair, PredictSubmap (the whole network) again;
//   one pass:   PredictLoopPair (the whole network, q/k captured on the way).
// Not a test; run by hand (see benchmarks/README.md):
//
//   loop_verification_benchmark --model_config C --model_path W
//       --image1 A --image2 B [--repeats 10] [--threads N]
//
// Prints the median wall-clock and process-CPU seconds per pair of each path.
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "vggt_slam/io/image.h"
#include "vggt_slam/pipeline/vggt_submap_predictor.h"
#include "vggt_slam/util/statistics.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {
namespace {

double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

void Measure(const char* name, int repeats, const std::function<void()>& run) {
  run();  // warm-up
  std::vector<double> wall, cpu;
  for (int i = 0; i < repeats; ++i) {
    const Timer timer;
    const double cpu_start = CpuSeconds();
    run();
    wall.push_back(timer.ElapsedSeconds());
    cpu.push_back(CpuSeconds() - cpu_start);
  }
  std::printf("%-34s wall %.4f s  cpu %.4f s  (median of %d)\n",
              name,
              Median(wall),
              Median(cpu),
              repeats);
}

int Main(int argc, char** argv) {
  VggtOptions options;
  options.device = ComputeDevice::kCpu;
  std::string image1, image2;
  int repeats = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--model_config") options.model_config = value;
    if (flag == "--model_path") options.model_path = value;
    if (flag == "--image1") image1 = value;
    if (flag == "--image2") image2 = value;
    if (flag == "--repeats") repeats = std::stoi(value);
    if (flag == "--threads") options.num_threads = std::stoi(value);
    if (flag == "--precision") options.precision = ParsePrecision(value);
  }
  if (image1.empty() || image2.empty()) {
    std::fprintf(stderr, "usage: see the comment at the top of the source\n");
    return 2;
  }
  KeyframeImage query, retrieved;
  query.image = ReadImage(image1);
  query.path = image1;
  retrieved.image = ReadImage(image2);
  retrieved.path = image2;
  retrieved.keyframe_index = 1;
  VggtSubmapPredictor predictor(options);
  std::printf("%s\n", predictor.Describe().c_str());
  Measure("two passes, rejected (score only)", repeats, [&] {
    predictor.MatchScore(query, retrieved, nullptr);
  });
  Measure("two passes, accepted (+ predict)", repeats, [&] {
    predictor.MatchScore(query, retrieved, nullptr);
    predictor.PredictSubmap({&query, &retrieved}, 0, true, nullptr);
  });
  Measure("one pass (PredictLoopPair)", repeats, [&] {
    predictor.PredictLoopPair(query, retrieved, 0, nullptr);
  });
  return 0;
}

}  // namespace
}  // namespace vggt_slam

int main(int argc, char** argv) { return vggt_slam::Main(argc, argv); }
