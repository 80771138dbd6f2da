#include "vggt_slam/util/progress.h"

#include <unistd.h>

#include <cstdio>

#include "vggt_slam/util/logging.h"

namespace vggt_slam {

ProgressBar::ProgressBar(std::string label, long long total)
    : label_(std::move(label)),
      total_(total),
      enabled_(::isatty(STDERR_FILENO) && GetLogLevel() != LogLevel::kQuiet),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::Update(long long done, const std::string& status) {
  if (!enabled_ || finished_) return;
  const auto now = std::chrono::steady_clock::now();
  // Redrawing more often than 10 Hz only costs time.
  if (done < total_ && now - last_draw_ < std::chrono::milliseconds(100))
    return;
  last_draw_ = now;
  const double elapsed_s = std::chrono::duration<double>(now - start_).count();
  const double fraction =
      total_ > 0 ? static_cast<double>(done) / static_cast<double>(total_)
                 : 1.0;
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(fraction * kWidth + 0.5);
  std::string bar(static_cast<size_t>(filled), '#');
  bar.resize(kWidth, '.');
  const double eta_s = done > 0
                           ? elapsed_s * static_cast<double>(total_ - done) /
                                 static_cast<double>(done)
                           : 0.0;
  char numbers[128];
  std::snprintf(numbers,
                sizeof(numbers),
                "%lld/%lld %.0fs ETA %.0fs ",
                done,
                total_,
                elapsed_s,
                eta_s);
  WriteToStderr("\r" + label_ + " [" + bar + "] " + numbers + status +
                "\033[K");
}

void ProgressBar::Finish() {
  if (!enabled_ || finished_) return;
  Update(total_);
  finished_ = true;
  WriteToStderr("\n");
}

}  // namespace vggt_slam
