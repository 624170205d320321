// The firmware core's configuration for a vector set (firmware/core/frame_pipeline.hpp
// fw::PipelineConfig) and what relates its output to the world: made from a scenario's
// [firmware] section (docs/scenarios.md), recorded as the manifest's "firmware" object
// (docs/vectors.md) and read back from it. Also the heading input the firmware gets.
#ifndef HC_SIM_FIRMWARE_SETUP_HPP
#define HC_SIM_FIRMWARE_SETUP_HPP

#include <cstdint>
#include <limits>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "firmware/core/frame_pipeline.hpp"

namespace hc::sim {

// The [firmware] section: how the firmware core (firmware/core/frame_pipeline.hpp) is configured
// for the set's golden frames (sim/frames.hpp makes it a fw::PipelineConfig).
struct FirmwareParams {
  double z_m = std::numeric_limits<double>::quiet_NaN();  // NaN: LED 0's height above the path
  std::string calibration = "geometric";  // "geometric" or a calibration file (as written)
  std::string calibration_path;           // the file, resolved against the scenario's folder
  double geometric_half_angle_deg = 20;   // extent of the geometric fit
  uint16_t min_sum = 100;
  uint16_t sat_code = 1023;
  uint8_t expected_count = 10;  // 0: not checked; default: the ADC schedule's per-channel count
};

// What the firmware core runs with for one set, and what relates its output to the world.
struct FirmwareSetup {
  fw::PipelineConfig config;
  // World position (um) of each carrier's LED: the firmware's (x, y) is the sensor's position
  // relative to the LED (sensor - LED, world axes after Eq. 19), so the sensor's world position
  // is led_xy_um[k] + (x, y).
  int64_t led_xy_um[fw::kCarriers][2] = {{0, 0}, {0, 0}};
  std::string calibration_source;  // "geometric (cosine, 20 deg)" or the calibration file's path
};

// The configuration `p` describes, for a firmware at the known height z_m (m) above the sensor
// and LEDs at world (x, y) led_xy_m[k] (m); `name` (the scenario's) prefixes messages. Loads the
// calibration file if `p` names one. Throws ScenarioError (sim/scenario_error.hpp) for a height
// out of range, a calibration that cannot be read or a configuration the firmware would refuse
// (fw::check_config), naming the reason.
FirmwareSetup make_firmware_setup(const FirmwareParams& p, double z_m,
                                  const double (&led_xy_m)[fw::kCarriers][2],
                                  const std::string& name);

// Manifest "firmware" object and back (exact: every field is an integer or a string). from_json
// throws vec::VectorSetError naming `where` and the field.
nlohmann::json firmware_setup_to_json(const FirmwareSetup& f);
FirmwareSetup firmware_setup_from_json(const nlohmann::json& j, const std::string& where);

// Heading (microradians, truth.csv) to the firmware's Q0.32 turns: round(urad 2^32 / (2 pi 1e6))
// modulo 2^32 (one IEEE double product: identical on every platform).
uint32_t heading_turns_from_urad(int64_t heading_urad);

}  // namespace hc::sim

#endif  // HC_SIM_FIRMWARE_SETUP_HPP
