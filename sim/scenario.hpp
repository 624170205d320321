// Scenario files: human-edited TOML (with comments) naming everything a vector set depends on:
// the world (sensor, LEDs, pose/trajectory, ambient, vibration), the chain's parameters, seeds
// and duration. docs/scenarios.md lists every key with its unit.
#ifndef HC_SIM_SCENARIO_HPP
#define HC_SIM_SCENARIO_HPP

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "dsp/chain.hpp"
#include "sim/firmware_setup.hpp"
#include "sim/scenario_error.hpp"
#include "sim/world.hpp"

namespace hc::sim {

// The [accuracy] section: what a HIL run (hypercube hil) holds the set's positions to. Recorded
// in the manifest's "accuracy" object only when a budget is given.
struct AccuracyParams {
  double budget_p95_mm = std::numeric_limits<double>::quiet_NaN();  // NaN: no budget
  int carrier = 0;  // the carrier whose positions are judged
  double paper_sigma_x_mm = std::numeric_limits<double>::quiet_NaN();  // the paper's figure, if any
  double paper_sigma_y_mm = std::numeric_limits<double>::quiet_NaN();
};

struct Scenario {
  std::string name;  // [scenario] name: also the vector set's folder name
  std::string description;
  double duration_s = 1.0;  // > 0, <= 600
  uint64_t seed = 1;        // master seed: noise, ADC noise, vibration derive from it
  WorldParams world;
  FirmwareParams firmware;  // the firmware core's configuration for the golden frames
  AccuracyParams accuracy;  // the HIL check's accuracy budget
  ChainParams chain;        // the receiver: TIA, band-pass, PLL, lock-in, ADC, schedule
  std::string source_toml;  // the file's text, as read (recorded in the manifest)
};

// Errors are ScenarioError (sim/scenario_error.hpp).

// Parses TOML text (`origin` names it in messages), applies `overrides` ("key.path=value", as
// given to --set; values parsed as TOML values), then validates. Throws ScenarioError.
Scenario parse_scenario(const std::string& toml_text, const std::string& origin,
                        const std::vector<std::string>& overrides = {});
// Reads and parses a file. Throws ScenarioError (also for a missing or unreadable file).
Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides = {});

// The scenario's [firmware] section made concrete (docs/scenarios.md): the calibration
// (geometric or from a calibration file), Z, thresholds. Throws ScenarioError for a
// configuration the firmware would refuse (fw::check_config), naming the reason.
FirmwareSetup firmware_setup(const Scenario& s);

// The sensor's Z that firmware.z_m defaults from (docs/scenarios.md, [firmware]): the
// trajectory's center_m, or a waypoint path's own z_m. Throws ScenarioError for a waypoint path
// whose Z varies (by more than 1 um): then the scenario must give firmware.z_m.
double path_z_m(const Scenario& s);

// The chain parameters a scenario implies: s.chain with the LED carriers (nominal and actual
// frequencies), ambient disturbers, dark current and seeds filled in from the world.
ChainParams chain_params(const Scenario& s);

// Every key a scenario accepts (dotted paths), for suggestions and docs. The keys of the i-th
// [[led]] table are listed as "led.0.<key>" and "led.1.<key>" (the form --set takes).
const std::vector<std::string>& scenario_keys();

// One documented key: the dotted path ("led.N.<key>" for the [[led]] tables), its TOML type,
// unit, default and meaning (docs/scenarios.md lists them).
struct ScenarioKeyInfo {
  std::string key;
  std::string type;
  std::string unit;
  std::string default_value;
  std::string meaning;
};
const std::vector<ScenarioKeyInfo>& scenario_key_info();

// How much of LED j's light carrier k's lock-in passes, relative to LED k's own at equal
// amplitude (docs/scenarios.md, "Carrier spacing"). Both LEDs are square waves (odd harmonics n
// at 1/n) and the square mixer's reference too (odd harmonics m at 1/m; the sine mixer has m = 1
// only): harmonic n of LED j, through carrier k's band-pass, mixed with reference harmonic m,
// leaves a beat at |n f_j - m f_k| that the lock-in's low-pass attenuates. `level` is the largest
// such product (harmonics below the Nyquist frequency), with its harmonics and beat.
struct Crosstalk {
  double level = 0;
  int led_harmonic = 1, ref_harmonic = 1;
  double beat_hz = 0;
};
Crosstalk carrier_crosstalk(const ChainParams& chain, double carrier_hz, double other_hz);
// The most crosstalk a scenario may have: one ADC code of full scale (2^-10, -60 dB).
static const double kMaxCarrierCrosstalk = 1.0 / 1024.0;
// The smallest spacing of a second carrier (fundamentals only) from `carrier_hz` whose crosstalk
// is at most kMaxCarrierCrosstalk, at the chain's band-pass Q and lock-in low-pass.
double min_carrier_spacing_hz(const ChainParams& chain, double carrier_hz);

// The nominal frequency given to the second carrier when a scenario has one [[led]] (its LED is
// absent, lit = false): the first of 11, 17 and 5 kHz at least 2 kHz away from `first_hz`.
double absent_carrier_hz(double first_hz);

}  // namespace hc::sim

#endif  // HC_SIM_SCENARIO_HPP
