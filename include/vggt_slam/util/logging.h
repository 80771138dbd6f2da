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
void LogWarning(
    const std::string& message);  // always shown, "warning: " prefix

// Writes `text` to stderr at once, under the lock the log lines take (for
// the progress bar, which shares stderr with them across threads).
void WriteToStderr(const std::string& text);

}  // namespace vggt_slam
