// The `hypercube` command-line program.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <exception>
#include <utility>
#include <vector>

#include "tools/command.hpp"
#include "tools/demo.hpp"
#include "tools/numeric_options.hpp"
#include "tools/vectors_cmd.hpp"
#include "tools/vectors_options.hpp"

namespace hc::tools {

std::vector<RegisteredCommand>& registered_commands() {
  static std::vector<RegisteredCommand> commands;
  return commands;
}

CommandRegistrar::CommandRegistrar(int order, Setup setup) {
  registered_commands().push_back({order, std::move(setup)});
}

}  // namespace hc::tools

int main(int argc, char** argv) {
  CLI::App app{"HyperCube LPS: bit-exact verification of the HyperCube sensor's signal chain"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("hypercube ") + HC_VERSION);

  hc::tools::DemoOptions demo;
  auto* d = app.add_subcommand("demo", "Run the chain and its twin on the paper's two setups");
  d->add_option("--out", demo.out_dir, "Output folder for CSV and PNG files")
      ->capture_default_str();
  d->add_option("--duration", demo.duration_s, "Seconds of signal per setup")
      ->capture_default_str()
      ->check(hc::tools::NumberIn(0.05, 600.0));
  bool quiet = false;
  d->add_flag("--quiet", quiet, "No progress on stderr");

  double digest_s = 0.3;
  auto* g = app.add_subcommand("digest", "Print digests of the chain's outputs on a fixed input");
  g->add_option("--duration", digest_s, "Seconds of signal per setup")
      ->capture_default_str()
      ->check(hc::tools::NumberIn(0.01, 60.0));

  hc::tools::GenOptions gen;
  auto* gc = app.add_subcommand("gen", "Generate vector sets from scenario files");
  hc::tools::add_gen_options(*gc, gen);

  hc::tools::VerifyOptions ver;
  auto* vc =
      app.add_subcommand("verify", "Re-run every bit-exact block of vector sets and compare");
  hc::tools::add_verify_options(*vc, ver);

  // Subcommands registered by tools/*_cmd.cpp (calibrate, analyze, firmware and HIL tools).
  auto& reg = hc::tools::registered_commands();
  std::stable_sort(reg.begin(), reg.end(),
                   [](const auto& a, const auto& b) { return a.order < b.order; });
  std::vector<std::pair<CLI::App*, hc::tools::Runner>> extra;
  for (const auto& c : reg) extra.push_back(c.setup(app));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; a bad option or value is bad input: exit 2, as every
    // command's own input errors do (CLI11's own codes, 105 and up, would collide with nothing
    // a script expects).
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    for (const auto& [sub, run] : extra) {
      if (sub->parsed()) return run();
    }
    if (d->parsed()) {
      demo.progress = !quiet;
      return hc::tools::run_demo(demo);
    }
    if (gc->parsed()) {
      return hc::tools::run_gen(gen);
    }
    if (vc->parsed()) {
      return hc::tools::run_verify(ver);
    }
    if (g->parsed()) {
      std::fputs(hc::tools::chain_digests(digest_s).c_str(), stdout);
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hypercube: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
