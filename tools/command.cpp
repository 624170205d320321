// The subcommand registry of tools/command.hpp.
#include "tools/command.hpp"

#include <utility>

namespace hc::tools {

std::vector<RegisteredCommand>& registered_commands() {
  static std::vector<RegisteredCommand> commands;
  return commands;
}

CommandRegistrar::CommandRegistrar(int order, Setup setup) {
  registered_commands().push_back({order, std::move(setup)});
}

}  // namespace hc::tools
