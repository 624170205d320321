// `hc_verify`: `hypercube verify` from a program that links only the chain, the vector-set code
// and the firmware core, so it cross-builds with few dependencies and runs under qemu-user
// (the aarch64 build of tools/test.sh, docs/vectors.md, "Portability").
#include "tools/vectors_options.hpp"

int main(int argc, char** argv) {
  return hc::tools::vectors_main<hc::tools::VerifyOptions>(
      argc, argv, "hc_verify", "re-run every bit-exact block of vector sets and compare",
      hc::tools::add_verify_options, hc::tools::run_verify);
}
