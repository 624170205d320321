// Subcommand registry of the `hypercube` program: each tools/<name>_cmd.cpp registers its
// subcommand with a static CommandRegistrar, so adding a command never edits hypercube.cpp.
#ifndef HC_TOOLS_COMMAND_HPP
#define HC_TOOLS_COMMAND_HPP

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace hc::tools {

// What runs when the subcommand was given; returns the exit code. Exceptions escaping it are
// printed as "hypercube: error: ..." with exit code 2.
using Runner = std::function<int()>;
// Adds the subcommand (and its options) to `app` and returns it with its runner. Options should
// be bound to state owned by the runner (a shared_ptr captured by both).
using Setup = std::function<std::pair<CLI::App*, Runner>(CLI::App& app)>;

struct CommandRegistrar {
  // `order` sorts the subcommands in --help (lower first).
  CommandRegistrar(int order, Setup setup);
};

struct RegisteredCommand {
  int order;
  Setup setup;
};
std::vector<RegisteredCommand>& registered_commands();

}  // namespace hc::tools

#endif  // HC_TOOLS_COMMAND_HPP
