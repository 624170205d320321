// `hc_digest`: the `hypercube digest` output from a program that links the chain alone, so the
// determinism check of tools/test.sh can build it at -O0 without the rest of the project.
#include <cstdio>

#include "tools/demo.hpp"

int main() {
  std::fputs(hc::tools::chain_digests(0.3).c_str(), stdout);
  return 0;
}
