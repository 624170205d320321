// The `hypercube` command-line program.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "tools/demo.hpp"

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
      ->check(CLI::Range(0.05, 600.0));
  bool quiet = false;
  d->add_flag("--quiet", quiet, "No progress on stderr");

  double digest_s = 0.3;
  auto* g = app.add_subcommand("digest", "Print digests of the chain's outputs on a fixed input");
  g->add_option("--duration", digest_s, "Seconds of signal per setup")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 60.0));

  CLI11_PARSE(app, argc, argv);
  try {
    if (d->parsed()) {
      demo.progress = !quiet;
      return hc::tools::run_demo(demo);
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
