#ifndef HC_TOOLS_VECTORS_CMD_HPP
#define HC_TOOLS_VECTORS_CMD_HPP

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace hc::tools {

struct GenOptions {
  std::vector<std::string> scenarios;
  std::string out;  // the set's folder (one scenario) or their parent (several)
  std::optional<uint64_t> seed;
  std::optional<double> duration_s;
  std::vector<std::string> overrides;  // --set key=value
  std::string note;                    // recorded in each manifest: why the set was (re)generated
  bool overwrite = false;
  bool progress = true;
  unsigned jobs = 2;
};

// 0: every set written; 1: a generation failed; 2: a scenario is invalid (nothing written).
int run_gen(const GenOptions& o);

struct VerifyOptions {
  std::vector<std::string> dirs;
  std::string junit, json;
  bool progress = true;
  unsigned jobs = 2;
};

// 0: every set bit-exact; 1: a stream differs; 2: a set could not be read (not a set, tampered,
// wrong format version, malformed file) or a report could not be written.
int run_verify(const VerifyOptions& o);

}  // namespace hc::tools

#endif  // HC_TOOLS_VECTORS_CMD_HPP
