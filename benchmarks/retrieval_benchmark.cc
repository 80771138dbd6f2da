// FLANN query time of the loop-closure descriptor database
// (frontend/retrieval.h) for 1k, 10k and 100k stored 8448-d descriptors:
// the exact linear scan (the baseline) against randomized kd-trees.
//
// Descriptors are synthetic but shaped like retrieval data: one "place" per
// 16 stored keyframes (a submap's worth), each descriptor a noisy copy of its
// place's centre, L2-normalised, so that same-place distances are ~0.6 and
// other-place distances ~1.4. Queries are fresh noisy copies of stored
// places. Counters: recall = fraction of queries whose approximate nearest
// neighbour is the exact one; build_s = wall time spent in AddSubmap
// (copying and indexing, without generating the data).
//
// 100k descriptors take 3.4 GB; only one database is alive at a time.
//   build/benchmarks/retrieval_benchmark --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <random>

#include "vggt_slam/frontend/retrieval.h"

namespace vggt_slam {
namespace {

constexpr int kDim = 8448;
constexpr int kFramesPerSubmap = 16;
constexpr int kQueries = 32;
constexpr float kNoise = 0.5f;

enum Mode { kExact = 0, kTrees8Checks512 = 1, kTrees8Checks2048 = 2 };

struct Setup {
  int64_t stored = 0;
  Mode mode = kExact;
  std::unique_ptr<DescriptorDatabase> database;
  DescriptorMatrix queries;
  double build_s = 0;
  double recall = -1;  // -1 until the exact answers for `stored` are known
};

// The exact nearest stored keyframe of each query, per database size.
std::map<int64_t, std::vector<std::pair<int, int>>>& ExactAnswers() {
  static std::map<int64_t, std::vector<std::pair<int, int>>> answers;
  return answers;
}

// Place centres and noise from one seeded generator: the same N gives the
// same data in every mode.
Eigen::RowVectorXf Centre(int place) {
  std::mt19937 rng(1000 + place);
  std::normal_distribution<float> normal(0.f, 1.f / std::sqrt(float(kDim)));
  Eigen::RowVectorXf centre(kDim);
  for (int i = 0; i < kDim; ++i) centre[i] = normal(rng);
  return centre;
}

void NoisyCopy(const Eigen::RowVectorXf& centre,
               std::mt19937& rng,
               Eigen::Ref<Eigen::RowVectorXf> out) {
  std::normal_distribution<float> normal(0.f, kNoise / std::sqrt(float(kDim)));
  for (int i = 0; i < kDim; ++i) out[i] = centre[i] + normal(rng);
  out.normalize();
}

Setup& Get(int64_t stored, Mode mode) {
  static Setup setup;
  if (setup.database != nullptr && setup.stored == stored &&
      setup.mode == mode) {
    return setup;
  }
  setup = Setup();  // free the previous database first
  setup.stored = stored;
  setup.mode = mode;
  RetrievalOptions options;
  options.exact_search_max_size =
      mode == kExact ? std::numeric_limits<int>::max() : 0;
  options.approximate_trees = 8;
  options.approximate_checks = mode == kTrees8Checks512 ? 512 : 2048;
  setup.database = std::make_unique<DescriptorDatabase>(kDim, options);
  std::mt19937 rng(7);
  const int submaps =
      static_cast<int>((stored + kFramesPerSubmap - 1) / kFramesPerSubmap);
  for (int s = 0; s < submaps; ++s) {
    const Eigen::RowVectorXf centre = Centre(s);
    DescriptorMatrix block(
        std::min<int64_t>(kFramesPerSubmap, stored - s * kFramesPerSubmap),
        kDim);
    for (int r = 0; r < block.rows(); ++r) NoisyCopy(centre, rng, block.row(r));
    const auto start = std::chrono::steady_clock::now();
    setup.database->AddSubmap(s, block);
    setup.build_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
  }
  std::mt19937 query_rng(11);
  setup.queries.resize(kQueries, kDim);
  for (int q = 0; q < kQueries; ++q) {
    NoisyCopy(Centre(static_cast<int>((q * 7919) % submaps)),
              query_rng,
              setup.queries.row(q));
  }

  std::vector<std::pair<int, int>> found;
  for (int q = 0; q < kQueries; ++q) {
    const auto nearest = setup.database->Nearest(setup.queries.row(q), 1, {});
    found.emplace_back(nearest.at(0).submap_index, nearest.at(0).frame_index);
  }
  if (mode == kExact) ExactAnswers()[stored] = found;
  const auto exact = ExactAnswers().find(stored);
  if (exact != ExactAnswers().end()) {
    int agree = 0;
    for (int q = 0; q < kQueries; ++q) agree += found[q] == exact->second[q];
    setup.recall = double(agree) / kQueries;
  }
  return setup;
}

void BM_Nearest(benchmark::State& state) {
  const int64_t stored = state.range(0);
  const Mode mode = static_cast<Mode>(state.range(1));
  Setup& setup = Get(stored, mode);
  int q = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        setup.database->Nearest(setup.queries.row(q), 1, {}));
    q = (q + 1) % kQueries;
  }
  state.counters["recall"] = setup.recall;
  state.counters["build_s"] = setup.build_s;
  state.SetLabel(mode == kExact             ? "exact linear"
                 : mode == kTrees8Checks512 ? "kd-trees 8, checks 512"
                                            : "kd-trees 8, checks 2048");
}

BENCHMARK(BM_Nearest)
    ->ArgsProduct({{1000, 10000, 100000},
                   {kExact, kTrees8Checks512, kTrees8Checks2048}})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vggt_slam

BENCHMARK_MAIN();
