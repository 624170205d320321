// The error every TOML front-end of sim/ throws (scenarios, robot scenarios): its message names
// the file, line and column where known, the key, what was expected, and (for an unknown key) the
// closest known key.
#ifndef HC_SIM_SCENARIO_ERROR_HPP
#define HC_SIM_SCENARIO_ERROR_HPP

#include <stdexcept>

namespace hc::sim {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace hc::sim

#endif  // HC_SIM_SCENARIO_ERROR_HPP
