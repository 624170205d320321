// `hc_gen`: `hypercube gen` from a program that links only the chain, the vector-set code and the
// firmware core, so that a set can be regenerated under qemu-user and compared byte for byte
// (the aarch64 build of tools/test.sh, docs/vectors.md, "Portability").
#include "tools/vectors_options.hpp"

int main(int argc, char** argv) {
  return hc::tools::vectors_main<hc::tools::GenOptions>(
      argc, argv, "hc_gen", "generate vector sets from scenario files", hc::tools::add_gen_options,
      hc::tools::run_gen);
}
