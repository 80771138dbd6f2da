// Wall-clock and process-CPU timing for the hand-run benchmarks:
// header-only, no libtorch.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <optional>
#include <string>
#include <vector>

#include "vggt_slam/util/string.h"

namespace vggt_slam::bench {

inline double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

struct Timing {
  double wall = 0, cpu = 0;
};

// Wall and CPU seconds of one call of f.
template <typename F>
Timing Once(F&& f) {
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = CpuSeconds();
  f();
  return {
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count(),
      CpuSeconds() - cpu_start};
}

// Median wall and CPU seconds of `repeats` calls of f (after one warm-up
// call unless `warm_up` is false).
template <typename F>
Timing Median(int repeats, F&& f, bool warm_up = true) {
  if (warm_up) f();
  std::vector<double> wall, cpu;
  for (int i = 0; i < repeats; ++i) {
    const Timing t = Once(f);
    wall.push_back(t.wall);
    cpu.push_back(t.cpu);
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

// The flag's value as a positive int; exits with 2 and a message otherwise.
inline int ParsePositive(const std::string& flag, const std::string& value) {
  const std::optional<long long> parsed = ParseInt(value);
  if (!parsed || *parsed < 1) {
    std::fprintf(stderr, "%s must be a positive integer\n", flag.c_str());
    std::exit(2);
  }
  return static_cast<int>(*parsed);
}

}  // namespace vggt_slam::bench
