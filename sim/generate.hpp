// Vector-set generation and verification (`hypercube gen`, `hypercube verify`).
//
// Generation runs the world (floating point) to make the stimulus and the ground truth, then the
// bit-exact chain on that stimulus, and writes every stream of docs/vectors.md through
// VectorSetWriter (atomic). Verification starts from the stored stimulus only: it checks the
// checksums, re-runs every bit-exact block and compares each golden stream exactly, locating a
// divergence at the first differing checkpoint (per-frame state digests) and sample.
#ifndef HC_SIM_GENERATE_HPP
#define HC_SIM_GENERATE_HPP

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sim/scenario.hpp"

namespace hc::sim {

// Progress callback: frames done, frames in all.
typedef std::function<void(uint64_t, uint64_t)> Progress;

struct GenerateSummary {
  std::string dir;
  uint64_t frames = 0;
  uint64_t conversions = 0;
  double locked_fraction[kNumCarriers] = {0, 0};  // of frames, per carrier
  uint64_t saturated_codes = 0;                   // codes at full scale (1023) while locked
  uint64_t bytes = 0;                             // of all files
};

// Writes the vector set of `s` to `dir` (std::runtime_error / vec::VectorSetError on failure;
// nothing is left under `dir` unless it completed). `note` is recorded in the manifest: why the
// set was (re)generated.
GenerateSummary generate_vector_set(const Scenario& s, const std::string& dir, bool overwrite,
                                    const Progress& progress = Progress(),
                                    const std::string& note = "");

// One stream's comparison.
struct StreamCheck {
  std::string block;   // synthesis..adc, or "manifest" / "design"
  std::string stream;  // file stem, e.g. "adc"
  bool passed = false;
  uint64_t rows = 0;
  std::string message;  // on failure: what differs, where, expected and got
  int64_t frame = -1, sample = -1;
  std::string column;
  int64_t expected = 0, got = 0;
};

struct VerifyReport {
  std::string dir;
  std::string name;  // scenario name from the manifest
  bool ok = false;
  std::string error;  // the set could not be read at all (not a set, tampered, ...)
  int64_t first_divergent_checkpoint = -1;  // frame of the first differing state digest
  std::string first_divergent_block;
  std::vector<StreamCheck> checks;
  double seconds = 0;
};

VerifyReport verify_vector_set(const std::string& dir, const Progress& progress = Progress());

// Reports for CI: JUnit XML (one testsuite per set, one testcase per stream) and a JSON summary.
std::string junit_xml(const std::vector<VerifyReport>& reports);
nlohmann::json reports_json(const std::vector<VerifyReport>& reports);

}  // namespace hc::sim

#endif  // HC_SIM_GENERATE_HPP
