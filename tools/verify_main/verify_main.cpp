// `hc_verify`: `hypercube verify` from a program that links only the chain, the vector-set code
// and the firmware core, so it cross-builds with few dependencies and runs under qemu-user
// (the aarch64 build of tools/test.sh, docs/vectors.md, "Portability").
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "tools/vectors_options.hpp"

int main(int argc, char** argv) {
  CLI::App app{"hc_verify: re-run every bit-exact block of vector sets and compare"};
  hc::tools::VerifyOptions o;
  hc::tools::add_verify_options(app, o);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // bad input is exit 2, as in `hypercube verify`
  }
  try {
    return hc::tools::run_verify(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hc_verify: error: %s\n", e.what());
    return 2;
  }
}
