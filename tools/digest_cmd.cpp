// `hypercube digest`: the chain's digests on a fixed input (tools/demo.hpp chain_digests; hc_digest
// prints the same from a program that links the chain alone).
#include <cstdio>
#include <memory>

#include "tools/command.hpp"
#include "tools/demo.hpp"
#include "tools/numeric_options.hpp"

namespace hc::tools {

namespace {

const CommandRegistrar reg(20, [](CLI::App& app) {
  auto seconds = std::make_shared<double>(0.3);
  CLI::App* c =
      app.add_subcommand("digest", "Print digests of the chain's outputs on a fixed input");
  c->add_option("--duration", *seconds, "Seconds of signal per setup")
      ->capture_default_str()
      ->check(NumberIn(0.01, 60.0));
  return std::make_pair(c, Runner([seconds] {
                          std::fputs(chain_digests(*seconds).c_str(), stdout);
                          return 0;
                        }));
});

}  // namespace

}  // namespace hc::tools
