// `hypercube verify`: the options of tools/vectors_options.hpp (shared with hc_verify), the work
// in tools/vectors_cmd.cpp.
#include <memory>

#include "tools/command.hpp"
#include "tools/vectors_cmd.hpp"
#include "tools/vectors_options.hpp"

namespace hc::tools {

namespace {

const CommandRegistrar reg(40, [](CLI::App& app) {
  auto o = std::make_shared<VerifyOptions>();
  CLI::App* c =
      app.add_subcommand("verify", "Re-run every bit-exact block of vector sets and compare");
  add_verify_options(*c, *o);
  return std::make_pair(c, Runner([o] { return run_verify(*o); }));
});

}  // namespace

}  // namespace hc::tools
