// A progress bar on stderr with rate and ETA. Silent when stderr is not a
// terminal (logs stay clean in CI) or when the log level is quiet.
#pragma once

#include <chrono>
#include <string>

namespace vggt_slam {

class ProgressBar {
 public:
  ProgressBar(std::string label, long long total);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  // Sets the number of finished items and an optional status text.
  void Update(long long done, const std::string& status = "");
  void Finish();

 private:
  std::string label_;
  long long total_;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace vggt_slam
