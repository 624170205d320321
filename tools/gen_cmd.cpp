// `hypercube gen`: the options of tools/vectors_options.hpp (shared with hc_gen), the work in
// tools/vectors_cmd.cpp.
#include <memory>

#include "tools/command.hpp"
#include "tools/vectors_cmd.hpp"
#include "tools/vectors_options.hpp"

namespace hc::tools {

namespace {

const CommandRegistrar reg(30, [](CLI::App& app) {
  auto o = std::make_shared<GenOptions>();
  CLI::App* c = app.add_subcommand("gen", "Generate vector sets from scenario files");
  add_gen_options(*c, *o);
  return std::make_pair(c, Runner([o] { return run_gen(*o); }));
});

}  // namespace

}  // namespace hc::tools
