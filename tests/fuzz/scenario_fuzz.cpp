// libFuzzer target for the scenario parser (hc::sim::parse_scenario): any input either parses
// or throws ScenarioError; nothing else may escape (libFuzzer reports an escaping exception, a
// crash, a sanitizer finding or a hang). An input whose first line is "#set:KEY=VALUE" (a TOML
// comment) also passes that override, so the --set path is fuzzed too. A parsed scenario must
// give the same chain parameters again through chain_params().
//   clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -I. tests/fuzz/scenario_fuzz.cpp
//   \
//     sim/*.cpp dsp/*.cpp -o /tmp/scenario_fuzz -lcrypto && /tmp/scenario_fuzz
//     tests/fuzz/corpus/scenario
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> overrides;
  if (text.rfind("#set:", 0) == 0) {
    const size_t nl = text.find('\n');
    overrides.push_back(text.substr(5, nl == std::string::npos ? std::string::npos : nl - 5));
  }
  try {
    const hc::sim::Scenario s = hc::sim::parse_scenario(text, "fuzz.toml", overrides);
    const hc::ChainParams c = hc::sim::chain_params(s);
    for (int k = 0; k < hc::kNumCarriers; ++k) {
      if (c.synth.led[k].freq_mhz != s.chain.synth.led[k].freq_mhz) std::abort();
      if (c.nominal_hz[k] != s.chain.nominal_hz[k]) std::abort();
    }
    if (s.duration_s <= 0 || s.duration_s > 600) std::abort();
  } catch (const hc::sim::ScenarioError&) {
    // the one expected failure
  }
  return 0;
}
