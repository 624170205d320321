#ifndef HC_TOOLS_DEMO_HPP
#define HC_TOOLS_DEMO_HPP

#include <string>

namespace hc::tools {

struct DemoOptions {
  std::string out_dir = "out/demo";
  double duration_s = 2.0;
  bool progress = true;
};

// Returns 0 when every PLL of a lit LED locked and none of a dark LED did, 1 otherwise.
int run_demo(const DemoOptions& o);

// Digests of the chain's outputs on a fixed input with every disturber and noise source on
// (both setups), one line per setup; identical across compilers and optimisation levels.
std::string chain_digests(double duration_s);

}  // namespace hc::tools

#endif  // HC_TOOLS_DEMO_HPP
