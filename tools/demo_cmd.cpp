// `hypercube demo`: the chain and its twin on the paper's two setups (tools/demo.hpp).
#include <memory>

#include "tools/command.hpp"
#include "tools/demo.hpp"
#include "tools/numeric_options.hpp"

namespace hc::tools {

namespace {

const CommandRegistrar reg(10, [](CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  auto quiet = std::make_shared<bool>(false);
  CLI::App* c = app.add_subcommand("demo", "Run the chain and its twin on the paper's two setups");
  c->add_option("--out", o->out_dir, "Output folder for CSV and PNG files")->capture_default_str();
  c->add_option("--duration", o->duration_s, "Seconds of signal per setup")
      ->capture_default_str()
      ->check(NumberIn(0.05, 600.0));
  c->add_flag("--quiet", *quiet, "No progress on stderr");
  return std::make_pair(c, Runner([o, quiet] {
                          o->progress = !*quiet;
                          return run_demo(*o);
                        }));
});

}  // namespace

}  // namespace hc::tools
