#include "vggt_slam/util/logging.h"

#include <atomic>
#include <iostream>
#include <mutex>

namespace vggt_slam {
namespace {
std::atomic<LogLevel> g_level{LogLevel::kNormal};
std::mutex g_mutex;

void Emit(const std::string& prefix, const std::string& message) {
  std::lock_guard<std::mutex> lock(g_mutex);
  std::cerr << prefix << message << '\n';
}
}  // namespace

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
