// Minimal leveled logging to stderr. Results go to stdout; logs never do.
#pragma once

#include <sstream>
#include <string>

namespace vggt_slam {

enum class LogLevel { kQuiet = 0, kNormal = 1, kVerbose = 2 };

void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();

void LogInfo(const std::string& message);     // shown unless quiet
void LogVerbose(const std::string& message);  // shown only when verbose
void LogWarning(const std::string& message);  // always shown, "warning: " prefix

}  // namespace vggt_slam
