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

// The board a command talks to, the same options everywhere: --port PORT (a real Mega, or a pty
// of `hypercube vboard`) or --vboard FW.elf (the virtual board in-process), exactly one of them.
inline void add_board_options(CLI::App* sub, std::string& port, std::string& vboard_elf) {
  auto* p = sub->add_option("--port", port,
                            "serial port of a real Mega (/dev/ttyACM0), or a pty of "
                            "`hypercube vboard`");
  auto* v = sub->add_option("--vboard", vboard_elf,
                            "run the virtual board in-process with this firmware ELF");
  p->excludes(v);
  v->excludes(p);
}
// After add_board_options: --eeprom FILE, the virtual board's EEPROM kept in a file across runs
// like a real board's (created if missing; hil/vboard.hpp); only with --vboard.
inline void add_eeprom_option(CLI::App* sub, std::string& eeprom_file) {
  sub->add_option("--eeprom", eeprom_file,
                  "virtual board: its EEPROM kept in this file across runs (created if missing)")
      ->needs(sub->get_option("--vboard"));
}
// Call from the subcommand's callback: exactly one board was given.
inline void require_one_board(const CLI::App* sub) {
  if (sub->count("--port") + sub->count("--vboard") != 1)
    throw CLI::ValidationError(sub->get_name(), "give the board: --port PORT or --vboard FW.elf");
}

}  // namespace hc::tools

#endif  // HC_TOOLS_COMMAND_HPP
