// The `hypercube` command-line program: every subcommand comes from a tools/*_cmd.cpp through
// its CommandRegistrar (tools/command.hpp).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>
#include <utility>
#include <vector>

#include "tools/command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"HyperCube LPS: bit-exact verification of the HyperCube sensor's signal chain"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("hypercube ") + HC_VERSION);

  auto& reg = hc::tools::registered_commands();
  std::stable_sort(reg.begin(), reg.end(),
                   [](const auto& a, const auto& b) { return a.order < b.order; });
  std::vector<std::pair<CLI::App*, hc::tools::Runner>> commands;
  for (const auto& c : reg) commands.push_back(c.setup(app));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; a bad option or value is bad input: exit 2, as every
    // command's own input errors do (CLI11's own codes, 105 and up, would collide with nothing
    // a script expects).
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    for (const auto& [sub, run] : commands) {
      if (sub->parsed()) return run();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hypercube: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
