// `hc_gen`: `hypercube gen` from a program that links only the chain, the vector-set code and the
// firmware core, so that a set can be regenerated under qemu-user and compared byte for byte
// (the aarch64 build of tools/test.sh, docs/vectors.md, "Portability").
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "tools/vectors_options.hpp"

int main(int argc, char** argv) {
  CLI::App app{"hc_gen: generate vector sets from scenario files"};
  hc::tools::GenOptions o;
  hc::tools::add_gen_options(app, o);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // bad input is exit 2, as in `hypercube gen`
  }
  try {
    return hc::tools::run_gen(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hc_gen: error: %s\n", e.what());
    return 2;
  }
}
