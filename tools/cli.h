// Shared plumbing for the vggt-slam subcommands: option parsing with CLI11,
// COLMAP-style flags, and one-line errors with well-defined exit codes.
//   exit 0: success (also for -h), 1: the command failed (bad input file,
//   failed computation), 2: bad usage (unknown/missing/malformed option).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>

#include "vggt_slam/util/error.h"

namespace vggt_slam::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

// An app named "vggt-slam <command>" that shows defaults in -h.
std::unique_ptr<CLI::App> MakeApp(const std::string& command,
                                  const std::string& description);

// Parses; returns -1 to continue, otherwise the exit code to return
// (0 after printing help, 2 after a one-line usage error on stderr).
int Parse(CLI::App& app, int argc, char** argv);

// A flag bound to an options field whose value is a name (an enum, a preset,
// a list): `parse` turns the text into the field's value, throwing
// InputError for a bad one (reported as a usage error), and `name` gives
// the default shown by -h from the field as it is. So the library's default
// is the flag's, never a copy of it.
template <class Field, class Parse, class Name>
CLI::Option* AddNamedOption(CLI::App& app,
                            const std::string& flag,
                            Field* field,
                            Parse parse,
                            Name name,
                            const std::string& description) {
  CLI::Option* option = app.add_option_function<std::string>(
      flag,
      [field, parse, flag](const std::string& text) {
        try {
          *field = parse(text);
        } catch (const InputError& error) {
          throw CLI::ValidationError(flag, error.what());
        }
      },
      description);
  option->default_str(std::string(name(*field)));
  return option;
}

// Runs `body`, turning exceptions into one line on stderr and exit code 1.
int RunGuarded(const std::string& command, const std::function<int()>& body);

}  // namespace vggt_slam::cli
