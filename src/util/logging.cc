#include "vggt_slam/util/logging.h"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace vggt_slam {
namespace {
std::atomic<LogLevel> g_level{LogLevel::kNormal};
std::mutex g_mutex;

void Emit(const std::string& prefix, const std::string& message) {
  WriteToStderr(prefix + message + "\n");
}
}  // namespace

void WriteToStderr(const std::string& text) {
  // One write per line under one lock, so that the reading thread's
  // progress bar never lands inside another thread's log line.
  std::lock_guard<std::mutex> lock(g_mutex);
  std::fwrite(text.data(), 1, text.size(), stderr);
  std::fflush(stderr);
}

void SetLogLevel(LogLevel level) { g_level = level; }
LogLevel GetLogLevel() { return g_level; }

void LogInfo(const std::string& message) {
  if (g_level >= LogLevel::kNormal) Emit("", message);
}

void LogVerbose(const std::string& message) {
  if (g_level >= LogLevel::kVerbose) Emit("", message);
}

void LogWarning(const std::string& message) { Emit("warning: ", message); }

}  // namespace vggt_slam
