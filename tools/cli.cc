#include "cli.h"

#include <exception>
#include <iostream>

#include "vggt_slam/util/error.h"

namespace vggt_slam::cli {

std::unique_ptr<CLI::App> MakeApp(const std::string& command, const std::string& description) {
  auto app = std::make_unique<CLI::App>(description, "vggt-slam " + command);
  app->option_defaults()->always_capture_default();
  app->get_formatter()->column_width(36);
  return app;
}

int Parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return kExitOk;
  } catch (const CLI::ParseError& error) {
    std::cerr << app.get_name() << ": " << error.what()
              << " (see '" << app.get_name() << " -h')\n";
    return kExitUsage;
  }
  return -1;
}

int RunGuarded(const std::string& command, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& error) {
    std::cerr << "vggt-slam " << command << ": error: " << error.what()
              << '\n';
  } catch (const std::exception& error) {
    std::cerr << "vggt-slam " << command << ": error: " << error.what()
              << '\n';
  }
  return kExitFailure;
}

}  // namespace vggt_slam::cli
