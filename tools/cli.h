// Shared plumbing for the vggt-slam subcommands: option parsing with CLI11,
// COLMAP-style flags, and one-line errors with well-defined exit codes.
//   exit 0: success (also for -h), 1: the command failed (bad input file,
//   failed computation), 2: bad usage (unknown/missing/malformed option).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>

namespace vggt_slam::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

// An app named "vggt-slam <command>" that shows defaults in -h.
std::unique_ptr<CLI::App> MakeApp(const std::string& command, const std::string& description);

// Parses; returns -1 to continue, otherwise the exit code to return
// (0 after printing help, 2 after a one-line usage error on stderr).
int Parse(CLI::App& app, int argc, char** argv);

// Runs `body`, turning exceptions into one line on stderr and exit code 1.
int RunGuarded(const std::string& command, const std::function<int()>& body);

}  // namespace vggt_slam::cli
