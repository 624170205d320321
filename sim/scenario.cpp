#include "sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "dsp/prng.hpp"
#include "sim/input_file.hpp"
#include "sim/toml_reader.hpp"

namespace hc::sim {

namespace {

// ---------------------------------------------------------------------------------------------
// The schema: every key, its type, unit, default and meaning. "led.N." keys belong to the i-th
// [[led]] table. The order is the documentation's.

struct KeyDef {
  const char* key;
  const char* type;
  const char* unit;
  const char* def;
  const char* meaning;
};

const KeyDef kKeys[] = {
    {"scenario.name", "string", "-", "file name without .toml",
     "name of the scenario and of the vector set's folder: letters, digits, '_', '-', '.'"},
    {"scenario.description", "string", "-", "\"\"", "free text, recorded in the manifest"},
    {"scenario.duration_s", "number", "s", "1.0", "length of the run, > 0 and <= 600"},
    {"scenario.seed", "integer", "-", "1",
     "master seed (>= 0): photodiode noise, ADC noise and vibration jitter derive from it"},

    {"sensor.area_mm2", "number", "mm^2", "7.5", "radiant sensitive area of each photodiode"},
    {"sensor.responsivity_a_w", "number", "A/W", "0.6", "responsivity at the LED wavelength"},
    {"sensor.dark_current_na", "number", "nA", "2.0",
     "dark current of each photodiode, 0 .. 100000"},
    {"sensor.sensitivity", "string", "-", "\"cosine\"",
     "angular sensitivity: \"cosine\", \"table\" (sensor.table) or \"fig3\" (built-in table)"},
    {"sensor.table", "array of [deg, rel]", "deg, 1", "-",
     "with sensitivity = \"table\": (angle from the optical axis, relative response) pairs, "
     "angles increasing from 0, responses in [0, 1], linear between, 0 beyond the last angle"},

    {"led.N.frequency_hz", "number", "Hz", "required",
     "nominal carrier: what the receiver is tuned to; 0 < f < 200000 (Nyquist)"},
    {"led.N.offset_ppm", "number", "ppm", "0",
     "the LED oscillator's error: actual = nominal (1 + ppm 1e-6); |ppm| <= 100000"},
    {"led.N.position_m", "[x, y, z]", "m", "required", "LED position, world frame"},
    {"led.N.axis", "[x, y, z]", "-", "[0, 0, -1]", "emission axis (any length > 0)"},
    {"led.N.intensity_mw_sr", "number", "mW/sr", "60", "radiant intensity on axis, >= 0"},
    {"led.N.half_angle_deg", "number", "deg", "60",
     "half-intensity angle, 0 < a < 90 (Lambertian order from it)"},
    {"led.N.lit", "boolean", "-", "true", "false: the LED is absent (its carrier sees nothing)"},

    {"ambient.preset", "string", "-", "\"dark\"",
     "dark, half_light, daylight, mains_flicker, fluorescent, led_lamp; the keys below "
     "override single values of the preset"},
    {"ambient.dc_ua", "number", "uA", "preset", "ambient photocurrent per photodiode, 0 .. 500"},
    {"ambient.flicker_depth", "number", "fraction", "preset",
     "mains flicker depth of the fundamental (2 x mains), of the ambient DC, 0 .. 1"},
    {"ambient.flicker_harmonics", "array of numbers", "fraction", "preset",
     "relative amplitudes of flicker harmonics 1..N (N <= 8), each -1 .. 1"},
    {"ambient.mains_hz", "number", "Hz", "preset", "mains frequency, 0 < f <= 1000"},
    {"ambient.ballast_hz", "number", "Hz", "preset",
     "fluorescent ballast frequency, 0 < f < 200000"},
    {"ambient.ballast_depth", "number", "fraction", "preset",
     "ballast modulation depth, of the ambient DC, 0 .. 1 (0 = off)"},
    {"ambient.pwm_hz", "number", "Hz", "preset", "LED-lamp PWM frequency, 0 < f < 200000"},
    {"ambient.pwm_duty", "number", "fraction", "preset", "LED-lamp PWM duty cycle, 0 < D <= 1"},
    {"ambient.pwm_depth", "number", "fraction", "preset",
     "half the PWM's peak-to-peak swing, of the ambient DC, 0 .. 1 (0 = off)"},

    {"trajectory.kind", "string", "-", "\"static\"",
     "\"static\", \"raster\", \"circle\" or \"waypoints\"; keys of another kind are an error"},
    {"trajectory.center_m", "[x, y, z]", "m", "[0, 0, 0]",
     "static position / raster centre / circle centre (all kinds but waypoints)"},
    {"trajectory.boresight", "[x, y, z]", "-", "[0, 0, 1]",
     "where the sensor looks at zero heading, roll and pitch (any length > 0)"},
    {"trajectory.heading_deg", "number", "deg", "0",
     "constant heading (rotation about the boresight), added to the kind's own heading"},
    {"trajectory.width_x_m", "number", "m", "0.6", "raster: row length along x, >= 0"},
    {"trajectory.width_y_m", "number", "m", "0.4", "raster: extent in y over the rows, >= 0"},
    {"trajectory.rows", "integer", "-", "5", "raster: number of rows, 1 .. 10000"},
    {"trajectory.speed_m_s", "number", "m/s", "0.2", "raster: speed along the path, > 0"},
    {"trajectory.radius_m", "number", "m", "0.5", "circle: radius, >= 0"},
    {"trajectory.period_s", "number", "s", "20", "circle: time for one turn, > 0"},
    {"trajectory.heading_amp_deg", "number", "deg", "0",
     "circle: heading = amp sin(2 pi t / heading_period_s), >= 0"},
    {"trajectory.heading_period_s", "number", "s", "10", "circle: heading period, > 0"},
    {"trajectory.waypoints_csv", "string", "path", "required for waypoints",
     "waypoints: CSV with header t_s,x_m,y_m,z_m,heading_deg, relative to the scenario file"},

    {"vibration.roll_amp_deg", "number", "deg", "0", "sinusoidal roll amplitude, 0 .. 45"},
    {"vibration.pitch_amp_deg", "number", "deg", "0",
     "sinusoidal pitch amplitude (cosine phase), 0 .. 45"},
    {"vibration.freq_hz", "number", "Hz", "8",
     "frequency of the roll/pitch sinusoid, 0 < f <= 500"},
    {"vibration.jitter_deg", "number", "deg", "0",
     "rms of a white roll/pitch jitter resampled every 1 ms, 0 .. 10"},

    {"firmware.z_m", "number", "m", "LED 0 height above the path (center_m, or the waypoints' z_m)",
     "the known height Z the firmware multiplies Eq. 1 by, > 0"},
    {"firmware.calibration", "string", "-", "\"geometric\"",
     "Eq. 1 coefficients: \"geometric\" (fitted to the exact cosine-sensitivity geometry) or a "
     "calibration file written by hypercube calibrate, relative to the scenario file"},
    {"firmware.geometric_half_angle_deg", "number", "deg", "20",
     "geometric calibration: LED directions within this angle of the boresight, 0.5 .. 54"},
    {"firmware.min_sum", "integer", "codes", "100",
     "weak-signal threshold on S_r + S_l (summed codes of a frame), 0 .. 65535"},
    {"firmware.sat_code", "integer", "code", "1023", "a code >= this flags saturation, 1 .. 1023"},
    {"firmware.expected_count", "integer", "-", "the ADC schedule's",
     "conversions per channel per frame the firmware expects, 0 (not checked) .. 64"},

    {"accuracy.budget_p95_mm", "number", "mm", "none",
     "hypercube hil: the 95th percentile of the position error (valid frames) must not exceed it, "
     "> 0"},
    {"accuracy.carrier", "integer", "-", "0", "the carrier whose positions are judged, 0 or 1"},
    {"accuracy.paper_sigma_x_mm", "number", "mm", "none",
     "the paper's sigma X for this experiment, printed beside the run's"},
    {"accuracy.paper_sigma_y_mm", "number", "mm", "none", "the paper's sigma Y, likewise"},

    {"chain.tia.rf_kohm", "number", "kOhm", "100", "TIA feedback resistor"},
    {"chain.tia.cf_pf", "number", "pF", "10", "TIA feedback capacitor"},
    {"chain.tia.hp_hz", "number", "Hz", "300", "AC-coupling corner"},
    {"chain.tia.rail_v", "number", "V", "2.4", "TIA swing around mid-supply"},
    {"chain.bandpass.q", "number", "-", "5", "band-pass quality factor, > 0.5"},
    {"chain.bandpass.gain", "number", "V/V", "10", "band-pass centre gain"},
    {"chain.bandpass.rail_v", "number", "V", "2.4", "band-pass output swing around mid-supply"},
    {"chain.pll.fn_hz", "number", "Hz", "100", "PLL natural frequency"},
    {"chain.pll.zeta", "number", "-", "0.707", "PLL damping"},
    {"chain.pll.tuning_range", "number", "fraction", "0.05",
     "NCO limited to carrier (1 +- range): the hold-in range"},
    {"chain.pll.ripple_pole_hz", "number", "Hz", "1000", "loop filter's ripple pole"},
    {"chain.pll.lock_tau_ms", "number", "ms", "3", "lock detector low-pass time constant"},
    {"chain.pll.lock_assert", "number", "-", "0.6", "lock detector: lock flag set above"},
    {"chain.pll.lock_deassert", "number", "-", "0.3", "lock detector: lock flag cleared below"},
    {"chain.pll.hysteresis_v", "number", "V", "0", "input comparator hysteresis (0 = sign)"},
    {"chain.lockin.lpf_hz", "number", "Hz", "100", "lock-in low-pass cut-off (-3 dB)"},
    {"chain.lockin.gain", "number", "V/V", "50", "lock-in output-stage DC gain"},
    {"chain.lockin.rail_lo_v", "number", "V", "0", "lock-in output's lower rail"},
    {"chain.lockin.rail_hi_v", "number", "V", "5", "lock-in output's upper rail"},
    {"chain.lockin.mixer", "string", "-", "\"square\"",
     "\"square\" (switching mixer), \"square_sampled\" (the same, naively sampled) or \"sine\" "
     "(multiplier)"},
    {"chain.adc.vref_v", "number", "V", "5", "ADC reference (AVcc)"},
    {"chain.adc.offset_lsb", "number", "LSB", "0", "ADC input-referred offset"},
    {"chain.adc.gain_error", "number", "fraction", "0", "ADC gain error (0.001 = +0.1 %)"},
    {"chain.adc.noise_lsb", "number", "LSB", "0", "ADC input-referred Gaussian noise sigma"},
    {"chain.noise.enabled", "boolean", "-", "true", "shot and amplifier noise of the photocurrent"},
    {"chain.noise.temperature_k", "number", "K", "300", "temperature of the feedback resistor"},
    {"chain.noise.amp_floor_pa_rthz", "number", "pA/sqrt(Hz)", "0.15",
     "input-referred amplifier current-noise floor"},
};

const char* const kTables[] = {
    "scenario",       "sensor",    "led",          "ambient",   "trajectory",
    "vibration",      "firmware",  "accuracy",     "chain",     "chain.tia",
    "chain.bandpass", "chain.pll", "chain.lockin", "chain.adc", "chain.noise"};

// Keys that apply only to one trajectory kind.
const std::map<std::string, std::string>& kind_of_key() {
  static const std::map<std::string, std::string> m = {
      {"trajectory.width_x_m", "raster"},
      {"trajectory.width_y_m", "raster"},
      {"trajectory.rows", "raster"},
      {"trajectory.speed_m_s", "raster"},
      {"trajectory.radius_m", "circle"},
      {"trajectory.period_s", "circle"},
      {"trajectory.heading_amp_deg", "circle"},
      {"trajectory.heading_period_s", "circle"},
      {"trajectory.waypoints_csv", "waypoints"},
  };
  return m;
}

std::string expand_led(const std::string& key, int i) {
  return "led." + std::to_string(i) + key.substr(5);  // "led.N" -> "led.<i>"
}

// The key table handed to the shared reader (sim/toml_reader.hpp).
const TomlSchema& schema() {
  static const TomlSchema s{scenario_keys(),
                            std::vector<std::string>(std::begin(kTables), std::end(kTables)),
                            "docs/scenarios.md",
                            "trajectory.radius_m=1.0",
                            "led",
                            static_cast<size_t>(kNumCarriers)};
  return s;
}

using Reader = TomlReader;

Eigen::Vector3d vec3(const Reader& r, const std::string& key, const Eigen::Vector3d& def) {
  const toml::node* n = r.find(key);
  if (n == nullptr) return def;
  const toml::array* a = n->as_array();
  if (a == nullptr || a->size() != 3) {
    r.type_error(key, "an array of three numbers [x, y, z]",
                 *n);  // (an array of another length is reported as "an array")
  }
  Eigen::Vector3d v;
  for (size_t i = 0; i < 3; ++i) {
    v[static_cast<Eigen::Index>(i)] = r.number_of(key + "[" + std::to_string(i) + "]", *a->get(i));
  }
  return v;
}

// ---------------------------------------------------------------------------------------------
// Value checks.

int32_t to_q15(double frac) {
  return static_cast<int32_t>(std::lround(frac * kQ15One));
}

void read_sensor(const Reader& r, SensorParams& s) {
  const double area = r.number("sensor.area_mm2", s.photodiode.area_m2 * 1e6);
  r.require("sensor.area_mm2", area > 0 && area <= 1e4, "> 0 and <= 10000 (mm^2)", area);
  s.photodiode.area_m2 = area * 1e-6;
  const double resp = r.number("sensor.responsivity_a_w", s.photodiode.responsivity_a_w);
  r.require("sensor.responsivity_a_w", resp > 0 && resp <= 10, "> 0 and <= 10 (A/W)", resp);
  s.photodiode.responsivity_a_w = resp;
  const double dark = r.number("sensor.dark_current_na", s.dark_current_a * 1e9);
  r.require("sensor.dark_current_na", dark >= 0 && dark <= 100000, ">= 0 and <= 100000 (nA)", dark);
  s.dark_current_a = dark * 1e-9;

  const std::string kind = r.choice("sensor.sensitivity", "cosine", {"cosine", "table", "fig3"});
  if (kind != "table" && r.has("sensor.table")) {
    r.fail("sensor.table", "sensor.table applies only with sensitivity = \"table\" (it is \"" +
                               kind + "\"): remove it or set sensor.sensitivity = \"table\"");
  }
  if (kind == "cosine") {
    s.sensitivity = SensitivityKind::Cosine;
    s.table.clear();
    return;
  }
  s.sensitivity = SensitivityKind::Table;
  if (kind == "fig3") {
    s.table = fig3_sensitivity_table();
    return;
  }
  const toml::node* n = r.find("sensor.table");
  if (n == nullptr) {
    r.fail("sensor.sensitivity",
           "sensitivity = \"table\" needs sensor.table = [[deg, rel], ...] (at least two rows)");
  }
  const toml::array* a = n->as_array();
  if (a == nullptr) r.type_error("sensor.table", "an array of [deg, rel] pairs", *n);
  s.table.clear();
  for (size_t i = 0; i < a->size(); ++i) {
    const std::string k = "sensor.table[" + std::to_string(i) + "]";
    const toml::array* row = a->get(i)->as_array();
    if (row == nullptr || row->size() != 2) {
      r.fail_at(k, *a->get(i),
                "expected a [deg, rel] pair for " + k + ", got " +
                    (row == nullptr ? toml_type_name(*a->get(i))
                                    : std::to_string(row->size()) + " values"));
    }
    const double deg = r.number_of(k + "[0]", *row->get(0));
    const double rel = r.number_of(k + "[1]", *row->get(1));
    if (i == 0 && deg != 0.0)
      r.fail_at(k, *a->get(i), k + " must start at 0 deg, got " + format_number(deg));
    if (i > 0 && !(deg > s.table.back().first)) {
      r.fail_at(k, *a->get(i),
                k + ": angles must increase, got " + format_number(deg) + " after " +
                    format_number(s.table.back().first));
    }
    if (deg > 180)
      r.fail_at(k, *a->get(i), k + ": angle must be <= 180 deg, got " + format_number(deg));
    if (rel < 0 || rel > 1) {
      r.fail_at(k, *a->get(i),
                k + ": relative response must be in [0, 1], got " + format_number(rel));
    }
    s.table.emplace_back(deg, rel);
  }
  if (s.table.size() < 2) {
    r.fail("sensor.table", "sensor.table needs at least two [deg, rel] rows, got " +
                               std::to_string(s.table.size()));
  }
}

void read_led(const Reader& r, int i, LedParams& led) {
  const std::string p = "led." + std::to_string(i) + ".";
  if (!r.has(p + "frequency_hz")) {
    r.fail("led", "[[led]] number " + std::to_string(i + 1) + " has no frequency_hz (Hz)");
  }
  if (!r.has(p + "position_m")) {
    r.fail("led", "[[led]] number " + std::to_string(i + 1) + " has no position_m = [x, y, z] (m)");
  }
  const double f = r.number(p + "frequency_hz", led.frequency_hz);
  if (!(f > 0))
    r.fail(p + "frequency_hz", p + "frequency_hz must be > 0 Hz, got " + format_number(f));
  if (f >= kFs / 2.0) {
    r.fail(p + "frequency_hz", p + "frequency_hz " + format_number(f) +
                                   " Hz is at or above the simulation's Nyquist frequency (" +
                                   format_number(kFs / 2.0) + " Hz)");
  }
  led.frequency_hz = f;
  const double ppm = r.number(p + "offset_ppm", 0.0);
  r.require(p + "offset_ppm", std::fabs(ppm) <= 100000, "within +-100000 (ppm)", ppm);
  led.offset_ppm = ppm;
  const double actual = f * (1.0 + ppm * 1e-6);
  if (actual >= kFs / 2.0) {
    r.fail(p + "offset_ppm", "the actual carrier of led." + std::to_string(i) + ", " +
                                 format_number(actual) + " Hz, is at or above Nyquist (200000 Hz)");
  }
  led.position = vec3(r, p + "position_m", led.position);
  led.axis = vec3(r, p + "axis", led.axis);
  if (!(led.axis.norm() > 1e-12)) r.fail(p + "axis", p + "axis must not be [0, 0, 0]");
  const double mw = r.number(p + "intensity_mw_sr", 60.0);
  r.require(p + "intensity_mw_sr", mw >= 0 && mw <= 1e6, ">= 0 and <= 1e6 (mW/sr)", mw);
  led.intensity_w_sr = mw * 1e-3;
  const double ha = r.number(p + "half_angle_deg", led.half_angle_deg);
  r.require(p + "half_angle_deg", ha > 0 && ha < 90, "> 0 and < 90 (deg)", ha);
  led.half_angle_deg = ha;
  led.lit = r.boolean(p + "lit", true);
}

void read_ambient(const Reader& r, AmbientParams& a) {
  const std::string preset = r.string("ambient.preset", "dark");
  try {
    a = ambient_preset(preset);
  } catch (const std::exception& e) {
    r.fail("ambient.preset", std::string("ambient.preset: ") + e.what());
  }
  a.preset = preset;
  if (r.has("ambient.dc_ua")) {
    const double v = r.number("ambient.dc_ua", 0);
    r.require("ambient.dc_ua", v >= 0 && v <= 500, ">= 0 and <= 500 (uA)", v);
    a.dc_a = v * 1e-6;
  }
  if (r.has("ambient.flicker_depth")) {
    const double v = r.number("ambient.flicker_depth", 0);
    r.require("ambient.flicker_depth", v >= 0 && v <= 1, "in [0, 1] (fraction of the DC)", v);
    a.flicker.depth_q15 = to_q15(v);
  }
  if (r.has("ambient.flicker_harmonics")) {
    const std::vector<double> h = r.numbers("ambient.flicker_harmonics");
    if (h.empty() || h.size() > static_cast<size_t>(kMaxFlickerHarmonics)) {
      r.fail("ambient.flicker_harmonics",
             "ambient.flicker_harmonics needs 1 to 8 values, got " + std::to_string(h.size()));
    }
    a.flicker.harmonics_q15.clear();
    for (double v : h) {
      r.require("ambient.flicker_harmonics", v >= -1 && v <= 1, "values in [-1, 1]", v);
      a.flicker.harmonics_q15.push_back(to_q15(v));
    }
  }
  if (r.has("ambient.mains_hz")) {
    const double v = r.number("ambient.mains_hz", 0);
    r.require("ambient.mains_hz", v > 0 && v <= 1000, "> 0 and <= 1000 (Hz)", v);
    a.flicker.mains_mhz = static_cast<uint64_t>(std::llround(v * 1000.0));
  }
  if (r.has("ambient.ballast_hz")) {
    const double v = r.number("ambient.ballast_hz", 0);
    r.require("ambient.ballast_hz", v > 0 && v < kFs / 2.0, "> 0 and below Nyquist (200000 Hz)", v);
    a.ballast.freq_mhz = static_cast<uint64_t>(std::llround(v * 1000.0));
  }
  if (r.has("ambient.ballast_depth")) {
    const double v = r.number("ambient.ballast_depth", 0);
    r.require("ambient.ballast_depth", v >= 0 && v <= 1, "in [0, 1] (fraction of the DC)", v);
    a.ballast.depth_q15 = to_q15(v);
  }
  if (r.has("ambient.pwm_hz")) {
    const double v = r.number("ambient.pwm_hz", 0);
    r.require("ambient.pwm_hz", v > 0 && v < kFs / 2.0, "> 0 and below Nyquist (200000 Hz)", v);
    a.pwm.freq_mhz = static_cast<uint64_t>(std::llround(v * 1000.0));
  }
  if (r.has("ambient.pwm_duty")) {
    const double v = r.number("ambient.pwm_duty", 0);
    r.require("ambient.pwm_duty", v > 0 && v <= 1, "> 0 and <= 1", v);
    const double thr = std::round(v * 4294967296.0);
    a.pwm.duty_threshold =
        thr >= 4294967295.0 ? 0xFFFFFFFFu : static_cast<uint32_t>(std::max(1.0, thr));
  }
  if (r.has("ambient.pwm_depth")) {
    const double v = r.number("ambient.pwm_depth", 0);
    r.require("ambient.pwm_depth", v >= 0 && v <= 1, "in [0, 1] (fraction of the DC)", v);
    a.pwm.depth_q15 = to_q15(v);
  }
}

void read_trajectory(const Reader& r, TrajectoryParams& t, const std::string& origin) {
  const std::string kind =
      r.choice("trajectory.kind", "static", {"static", "raster", "circle", "waypoints"});
  for (const auto& [key, k] : kind_of_key()) {
    if (k != kind && r.has(key)) {
      r.fail(key, key + " applies to trajectory.kind = \"" + k + "\", not \"" + kind +
                      "\": remove it or change trajectory.kind");
    }
  }
  if (kind == "waypoints" && r.has("trajectory.center_m")) {
    r.fail("trajectory.center_m",
           "trajectory.center_m does not apply to kind = \"waypoints\" (the CSV gives positions)");
  }
  t.center = vec3(r, "trajectory.center_m", t.center);
  t.boresight = vec3(r, "trajectory.boresight", t.boresight);
  t.heading_deg = r.number("trajectory.heading_deg", t.heading_deg);
  r.require("trajectory.heading_deg", std::fabs(t.heading_deg) <= 360, "within +-360 (deg)",
            t.heading_deg);
  if (!(t.boresight.norm() > 1e-12)) {
    r.fail("trajectory.boresight", "trajectory.boresight must not be [0, 0, 0]");
  }
  if (kind == "static") {
    t.kind = TrajectoryKind::Static;
  } else if (kind == "raster") {
    t.kind = TrajectoryKind::Raster;
    t.width_x_m = r.number("trajectory.width_x_m", t.width_x_m);
    r.require("trajectory.width_x_m", t.width_x_m >= 0 && t.width_x_m <= 1000,
              ">= 0 and <= 1000 (m)", t.width_x_m);
    t.width_y_m = r.number("trajectory.width_y_m", t.width_y_m);
    r.require("trajectory.width_y_m", t.width_y_m >= 0 && t.width_y_m <= 1000,
              ">= 0 and <= 1000 (m)", t.width_y_m);
    const int64_t rows = r.integer("trajectory.rows", t.rows);
    r.require("trajectory.rows", rows >= 1 && rows <= 10000, ">= 1 and <= 10000",
              static_cast<double>(rows));
    t.rows = static_cast<int>(rows);
    t.speed_m_s = r.number("trajectory.speed_m_s", t.speed_m_s);
    r.require("trajectory.speed_m_s", t.speed_m_s > 0 && t.speed_m_s <= 100, "> 0 and <= 100 (m/s)",
              t.speed_m_s);
  } else if (kind == "circle") {
    t.kind = TrajectoryKind::Circle;
    t.radius_m = r.number("trajectory.radius_m", t.radius_m);
    r.require("trajectory.radius_m", t.radius_m >= 0 && t.radius_m <= 1000, ">= 0 and <= 1000 (m)",
              t.radius_m);
    t.period_s = r.number("trajectory.period_s", t.period_s);
    r.require("trajectory.period_s", t.period_s > 0, "> 0 (s)", t.period_s);
    t.heading_amp_deg = r.number("trajectory.heading_amp_deg", t.heading_amp_deg);
    r.require("trajectory.heading_amp_deg", t.heading_amp_deg >= 0 && t.heading_amp_deg <= 360,
              ">= 0 and <= 360 (deg)", t.heading_amp_deg);
    t.heading_period_s = r.number("trajectory.heading_period_s", t.heading_period_s);
    r.require("trajectory.heading_period_s", t.heading_period_s > 0, "> 0 (s)", t.heading_period_s);
  } else {
    t.kind = TrajectoryKind::Waypoints;
    if (!r.has("trajectory.waypoints_csv")) {
      r.fail("trajectory.kind",
             "trajectory.kind = \"waypoints\" needs trajectory.waypoints_csv (a CSV path)");
    }
    std::string csv = r.string("trajectory.waypoints_csv", "");
    if (csv.empty()) r.fail("trajectory.waypoints_csv", "trajectory.waypoints_csv is empty");
    std::filesystem::path path(csv);
    if (path.is_relative()) {
      const std::filesystem::path dir = std::filesystem::path(origin).parent_path();
      if (!dir.empty()) path = dir / path;
    }
    t.waypoints_csv = path.string();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
      r.fail("trajectory.waypoints_csv",
             "trajectory.waypoints_csv: '" + t.waypoints_csv + "' " +
                 (std::filesystem::exists(path, ec) ? "is not a regular file" : "does not exist") +
                 " (a relative path is taken from the scenario file's folder)");
    }
    try {
      load_waypoints(t);
    } catch (const std::exception& e) {
      r.fail("trajectory.waypoints_csv", std::string("waypoints: ") + e.what());
    }
  }
}

void read_vibration(const Reader& r, VibrationParams& v) {
  v.roll_amp_deg = r.number("vibration.roll_amp_deg", v.roll_amp_deg);
  r.require("vibration.roll_amp_deg", v.roll_amp_deg >= 0 && v.roll_amp_deg <= 45,
            ">= 0 and <= 45 (deg)", v.roll_amp_deg);
  v.pitch_amp_deg = r.number("vibration.pitch_amp_deg", v.pitch_amp_deg);
  r.require("vibration.pitch_amp_deg", v.pitch_amp_deg >= 0 && v.pitch_amp_deg <= 45,
            ">= 0 and <= 45 (deg)", v.pitch_amp_deg);
  v.freq_hz = r.number("vibration.freq_hz", v.freq_hz);
  r.require("vibration.freq_hz", v.freq_hz > 0 && v.freq_hz <= 500, "> 0 and <= 500 (Hz)",
            v.freq_hz);
  v.jitter_deg = r.number("vibration.jitter_deg", v.jitter_deg);
  r.require("vibration.jitter_deg", v.jitter_deg >= 0 && v.jitter_deg <= 10, ">= 0 and <= 10 (deg)",
            v.jitter_deg);
}

// The chain's physical parameters; their ranges are the blocks' own (checked when the chain is
// constructed in validation).
void read_chain(const Reader& r, ChainParams& c) {
  c.tia.rf_ohm = r.number("chain.tia.rf_kohm", c.tia.rf_ohm * 1e-3) * 1e3;
  c.tia.cf_farad = r.number("chain.tia.cf_pf", c.tia.cf_farad * 1e12) * 1e-12;
  c.tia.hp_hz = r.number("chain.tia.hp_hz", c.tia.hp_hz);
  c.tia.rail_v = r.number("chain.tia.rail_v", c.tia.rail_v);
  c.bandpass.q = r.number("chain.bandpass.q", c.bandpass.q);
  c.bandpass.gain = r.number("chain.bandpass.gain", c.bandpass.gain);
  c.bandpass.rail_v = r.number("chain.bandpass.rail_v", c.bandpass.rail_v);
  c.pll.fn_hz = r.number("chain.pll.fn_hz", c.pll.fn_hz);
  c.pll.zeta = r.number("chain.pll.zeta", c.pll.zeta);
  c.pll.tuning_range = r.number("chain.pll.tuning_range", c.pll.tuning_range);
  c.pll.ripple_pole_hz = r.number("chain.pll.ripple_pole_hz", c.pll.ripple_pole_hz);
  c.pll.lock_tau_s = r.number("chain.pll.lock_tau_ms", c.pll.lock_tau_s * 1e3) * 1e-3;
  c.pll.lock_assert = r.number("chain.pll.lock_assert", c.pll.lock_assert);
  c.pll.lock_deassert = r.number("chain.pll.lock_deassert", c.pll.lock_deassert);
  c.pll.hysteresis_v = r.number("chain.pll.hysteresis_v", c.pll.hysteresis_v);
  c.lockin.lpf_hz = r.number("chain.lockin.lpf_hz", c.lockin.lpf_hz);
  c.lockin.gain = r.number("chain.lockin.gain", c.lockin.gain);
  c.lockin.rail_lo_v = r.number("chain.lockin.rail_lo_v", c.lockin.rail_lo_v);
  c.lockin.rail_hi_v = r.number("chain.lockin.rail_hi_v", c.lockin.rail_hi_v);
  const std::string mixer =
      r.choice("chain.lockin.mixer", "square", {"square", "square_sampled", "sine"});
  c.lockin.mixer = mixer == "sine"             ? MixerKind::Sine
                   : mixer == "square_sampled" ? MixerKind::SquareSampled
                                               : MixerKind::Square;
  c.adc.vref_v = r.number("chain.adc.vref_v", c.adc.vref_v);
  c.adc.offset_lsb = r.number("chain.adc.offset_lsb", c.adc.offset_lsb);
  c.adc.gain_error = r.number("chain.adc.gain_error", c.adc.gain_error);
  c.adc.noise_lsb = r.number("chain.adc.noise_lsb", c.adc.noise_lsb);
  c.synth.noise.enabled = r.boolean("chain.noise.enabled", c.synth.noise.enabled);
  c.synth.noise.temperature_k = r.number("chain.noise.temperature_k", c.synth.noise.temperature_k);
  c.synth.noise.amp_floor_pa_rthz =
      r.number("chain.noise.amp_floor_pa_rthz", c.synth.noise.amp_floor_pa_rthz);
}

void read_firmware(const Reader& r, FirmwareParams& f, const std::string& origin,
                   uint8_t schedule_count) {
  if (r.has("firmware.z_m")) {
    f.z_m = r.number("firmware.z_m", 0);
    r.require("firmware.z_m", f.z_m > 0 && f.z_m < 2000, "> 0 and < 2000 (m)", f.z_m);
  }
  f.calibration = r.string("firmware.calibration", f.calibration);
  if (f.calibration.empty()) {
    r.fail("firmware.calibration",
           "firmware.calibration is empty: give \"geometric\" or a calibration file");
  }
  if (f.calibration != "geometric") {
    const std::filesystem::path p(f.calibration);
    f.calibration_path =
        p.is_absolute() ? p.string() : (std::filesystem::path(origin).parent_path() / p).string();
  }
  f.geometric_half_angle_deg =
      r.number("firmware.geometric_half_angle_deg", f.geometric_half_angle_deg);
  r.require("firmware.geometric_half_angle_deg",
            f.geometric_half_angle_deg >= 0.5 && f.geometric_half_angle_deg <= 54,
            ">= 0.5 and <= 54 (deg)", f.geometric_half_angle_deg);
  const int64_t ms = r.integer("firmware.min_sum", f.min_sum);
  r.require("firmware.min_sum", ms >= 0 && ms <= 65535, "0 .. 65535", static_cast<double>(ms));
  f.min_sum = static_cast<uint16_t>(ms);
  const int64_t sat = r.integer("firmware.sat_code", f.sat_code);
  r.require("firmware.sat_code", sat >= 1 && sat <= 1023, "1 .. 1023", static_cast<double>(sat));
  f.sat_code = static_cast<uint16_t>(sat);
  const int64_t ec = r.integer("firmware.expected_count", schedule_count);
  r.require("firmware.expected_count", ec >= 0 && ec <= 64, "0 .. 64", static_cast<double>(ec));
  f.expected_count = static_cast<uint8_t>(ec);
}

void read_accuracy(const Reader& r, AccuracyParams& a) {
  if (r.has("accuracy.budget_p95_mm")) {
    a.budget_p95_mm = r.number("accuracy.budget_p95_mm", 0);
    r.require("accuracy.budget_p95_mm", a.budget_p95_mm > 0 && a.budget_p95_mm < 1e6, "> 0 (mm)",
              a.budget_p95_mm);
  }
  const int64_t c = r.integer("accuracy.carrier", a.carrier);
  r.require("accuracy.carrier", c == 0 || c == 1, "0 or 1", static_cast<double>(c));
  a.carrier = static_cast<int>(c);
  for (auto [key, v] : {std::pair{"accuracy.paper_sigma_x_mm", &a.paper_sigma_x_mm},
                        std::pair{"accuracy.paper_sigma_y_mm", &a.paper_sigma_y_mm}}) {
    if (!r.has(key)) continue;
    *v = r.number(key, 0);
    r.require(key, *v > 0, "> 0 (mm)", *v);
  }
}

bool valid_name(const std::string& n) {
  if (n.empty() || n.size() > 100 || n == "." || n == "..") return false;
  for (char ch : n) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '_' || ch == '-' || ch == '.';
    if (!ok) return false;
  }
  return true;
}

uint64_t world_seed_of(uint64_t seed) {
  uint64_t x = seed ^ 0x776F726C64ull;  // "world"
  return prng::splitmix64(x);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const std::vector<ScenarioKeyInfo>& scenario_key_info() {
  static const std::vector<ScenarioKeyInfo> v = [] {
    std::vector<ScenarioKeyInfo> out;
    for (const KeyDef& k : kKeys) out.push_back({k.key, k.type, k.unit, k.def, k.meaning});
    return out;
  }();
  return v;
}

const std::vector<std::string>& scenario_keys() {
  static const std::vector<std::string> v = [] {
    std::vector<std::string> out;
    for (const KeyDef& k : kKeys) {
      const std::string key = k.key;
      if (key.rfind("led.N.", 0) == 0) {
        for (int i = 0; i < kNumCarriers; ++i) out.push_back(expand_led(key, i));
      } else {
        out.push_back(key);
      }
    }
    return out;
  }();
  return v;
}

namespace {

// |H| of the band-pass tuned to f0 at f, relative to its centre: the 2nd-order band-pass whose
// discrete twin is dsp/bandpass.hpp.
double bandpass_gain(double q, double f0, double f) {
  const double d = q * (f / f0 - f0 / f);
  return 1.0 / std::sqrt(1.0 + d * d);
}

}  // namespace

Crosstalk carrier_crosstalk(const ChainParams& chain, double carrier_hz, double other_hz) {
  const Lockin lockin(chain.lockin);
  const double dc = std::abs(lockin.lpf_response(0.0));
  const double nyquist = kFs / 2.0;
  const int max_m = chain.lockin.mixer == MixerKind::Sine ? 1 : 1 << 20;
  Crosstalk worst;
  worst.level = -1;
  for (int n = 1; n * other_hz < nyquist; n += 2) {
    const double led = bandpass_gain(chain.bandpass.q, carrier_hz, n * other_hz) / n;
    for (int m = 1; m <= max_m && m * carrier_hz < nyquist; m += 2) {
      const double beat = std::fabs(n * other_hz - m * carrier_hz);
      const double level = led / m * std::abs(lockin.lpf_response(beat)) / dc;
      if (level > worst.level) worst = {level, n, m, beat};
    }
  }
  return worst;
}

double min_carrier_spacing_hz(const ChainParams& chain, double carrier_hz) {
  // Fundamentals only, the worse of the two sides; the level falls with the spacing.
  const Lockin lockin(chain.lockin);
  const double dc = std::abs(lockin.lpf_response(0.0));
  const auto level = [&](double df) {
    const double lpf = std::abs(lockin.lpf_response(df)) / dc;
    return lpf * std::max(bandpass_gain(chain.bandpass.q, carrier_hz, carrier_hz + df),
                          bandpass_gain(chain.bandpass.q, carrier_hz, carrier_hz - df));
  };
  double lo = 0, hi = carrier_hz * 0.999;
  if (level(hi) > kMaxCarrierCrosstalk) return hi;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (level(mid) > kMaxCarrierCrosstalk ? lo : hi) = mid;
  }
  return hi;
}

double absent_carrier_hz(double first_hz) {
  for (double f : {11000.0, 17000.0, 5000.0}) {
    if (std::fabs(f - first_hz) >= 2000.0) return f;
  }
  return 11000.0;  // not reached: the three candidates are 6 kHz apart
}

double path_z_m(const Scenario& s) {
  const TrajectoryParams& t = s.world.trajectory;
  if (t.kind != TrajectoryKind::Waypoints || t.waypoints.empty()) return t.center.z();
  // A waypoint path gives its own Z (center_m does not apply to it). The firmware knows one
  // height: a path whose Z varies needs firmware.z_m, the height the firmware is to assume.
  double lo = t.waypoints.front()[3], hi = lo;
  for (const auto& w : t.waypoints) {
    lo = std::min(lo, w[3]);
    hi = std::max(hi, w[3]);
  }
  if (hi - lo > 1e-6) {
    throw ScenarioError(s.name + ": the waypoints' z_m varies from " + std::to_string(lo) + " to " +
                        std::to_string(hi) +
                        " m but the firmware assumes one known height: give firmware.z_m "
                        "(the LED's height above the sensor the firmware is to use)");
  }
  return lo;
}

FirmwareSetup firmware_setup(const Scenario& s) {
  const FirmwareParams& p = s.firmware;
  const double z_m = std::isnan(p.z_m) ? s.world.led[0].position.z() - path_z_m(s) : p.z_m;
  double led_xy_m[fw::kCarriers][2];
  for (int k = 0; k < fw::kCarriers; ++k) {
    led_xy_m[k][0] = s.world.led[k].position.x();
    led_xy_m[k][1] = s.world.led[k].position.y();
  }
  return make_firmware_setup(p, z_m, led_xy_m, s.name);
}

ChainParams chain_params(const Scenario& s) {
  ChainParams c = s.chain;
  for (int k = 0; k < kNumCarriers; ++k) {
    const LedParams& led = s.world.led[k];
    c.nominal_hz[k] = led.frequency_hz;
    const double actual_mhz = led.frequency_hz * 1000.0 * (1.0 + led.offset_ppm * 1e-6);
    c.synth.led[k].freq_mhz =
        actual_mhz > 0 ? static_cast<uint64_t>(std::llround(actual_mhz)) : uint64_t{0};
    c.synth.led[k].area_sampled = true;
  }
  c.synth.flicker = s.world.ambient.flicker;
  c.synth.ballast = s.world.ambient.ballast;
  c.synth.pwm = s.world.ambient.pwm;
  c.synth.dark_pa = static_cast<int32_t>(std::llround(s.world.sensor.dark_current_a * 1e12));
  c.synth.noise.seed = s.seed;
  c.adc.seed = s.seed;  // Xoshiro256ss(seed, 3): streams 0..2 are the photodiodes' noise
  c.adc.stream = kNumPhotodiodes;
  return c;
}

namespace {

std::string db(double level) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f dB", 20.0 * std::log10(std::max(level, 1e-30)));
  return b;
}

// Two lit LEDs must be carriers the demodulator can separate (docs/scenarios.md, "Carrier
// spacing"): neither inside the other's PLL hold-in range (the loop could lock to the wrong LED)
// and each passed by the other's lock-in below kMaxCarrierCrosstalk.
void check_carrier_spacing(const Reader& r, const Scenario& s) {
  const ChainParams& c = s.chain;
  for (int k = 0; k < kNumCarriers; ++k) {
    const int j = 1 - k;
    const double fk = s.world.led[k].frequency_hz, fj = s.world.led[j].frequency_hz;
    const std::string key = "led." + std::to_string(std::max(j, k)) + ".frequency_hz";
    const std::string pair = "carriers " + format_number(s.world.led[0].frequency_hz) + " and " +
                             format_number(s.world.led[1].frequency_hz) + " Hz";
    const double spacing = min_carrier_spacing_hz(c, fk);
    const std::string need = "; at this chain (band-pass Q " + format_number(c.bandpass.q) +
                             ", lock-in low-pass " + format_number(c.lockin.lpf_hz) +
                             " Hz) a second carrier must be at least " +
                             format_number(std::ceil(spacing)) + " Hz from " + format_number(fk) +
                             " Hz (docs/scenarios.md, \"Carrier spacing\")";
    const double hold_in = fk * c.pll.tuning_range;
    if (std::fabs(fj - fk) <= hold_in) {
      r.fail(key, pair + ": led." + std::to_string(j) + " lies inside carrier " +
                      std::to_string(k) + "'s PLL hold-in range (" + format_number(fk) + " +- " +
                      format_number(hold_in) + " Hz), so that PLL can lock to the wrong LED" +
                      need);
    }
    const Crosstalk x = carrier_crosstalk(c, fk, fj);
    if (x.level > kMaxCarrierCrosstalk) {
      const std::string what =
          x.led_harmonic == 1 && x.ref_harmonic == 1
              ? "led." + std::to_string(j) + "'s carrier"
              : "harmonic " + std::to_string(x.led_harmonic) + " of led." + std::to_string(j) +
                    " (" + format_number(x.led_harmonic * fj) + " Hz) against reference harmonic " +
                    std::to_string(x.ref_harmonic) + " (" + format_number(x.ref_harmonic * fk) +
                    " Hz)";
      r.fail(key, pair + " cannot be separated: carrier " + std::to_string(k) +
                      "'s lock-in passes " + what + " as a beat of " + format_number(x.beat_hz) +
                      " Hz at " + db(x.level) + ", above the " + db(kMaxCarrierCrosstalk) +
                      " (one ADC code of full scale) the demodulator needs" + need);
    }
  }
}

}  // namespace

Scenario parse_scenario(const std::string& toml_text, const std::string& origin,
                        const std::vector<std::string>& overrides) {
  Scenario s;
  s.source_toml = toml_text;

  const Reader r(schema(), toml_text, origin, overrides);

  // [scenario]
  std::string stem = std::filesystem::path(origin).stem().string();
  if (!valid_name(stem)) stem = "scenario";
  s.name = r.string("scenario.name", stem);
  if (!valid_name(s.name)) {
    r.fail("scenario.name", "scenario.name \"" + s.name +
                                "\" must be 1 to 100 letters, digits, '_', '-' or '.' (it names "
                                "the vector set's folder)");
  }
  s.description = r.string("scenario.description", "");
  s.duration_s = r.number("scenario.duration_s", s.duration_s);
  r.require("scenario.duration_s", s.duration_s > 0 && s.duration_s <= 600, "> 0 and <= 600 (s)",
            s.duration_s);
  const int64_t seed = r.integer("scenario.seed", 1);
  r.require("scenario.seed", seed >= 0, ">= 0", static_cast<double>(seed));
  s.seed = static_cast<uint64_t>(seed);

  read_sensor(r, s.world.sensor);

  // [[led]]
  const toml::node* leds = r.find("led");
  const size_t n_led = leds == nullptr ? 0 : leds->as_array()->size();
  if (n_led == 0) {
    throw ScenarioError(origin + ": a scenario needs one or two [[led]] tables, found none");
  }
  if (n_led > static_cast<size_t>(kNumCarriers)) {
    r.fail("led", "more than two [[led]] tables (" + std::to_string(n_led) +
                      "): the receiver demodulates two carriers");
  }
  for (size_t i = 0; i < n_led; ++i) read_led(r, static_cast<int>(i), s.world.led[i]);
  if (n_led == 1) {
    s.world.led[1] = s.world.led[0];  // same geometry, never lit
    s.world.led[1].frequency_hz = absent_carrier_hz(s.world.led[0].frequency_hz);
    s.world.led[1].offset_ppm = 0;
    s.world.led[1].lit = false;
  } else if (s.world.led[0].frequency_hz == s.world.led[1].frequency_hz) {
    r.fail("led.1.frequency_hz", "led.0 and led.1 have the same nominal frequency (" +
                                     format_number(s.world.led[0].frequency_hz) +
                                     " Hz): each carrier needs its own");
  }

  read_ambient(r, s.world.ambient);
  read_trajectory(r, s.world.trajectory, origin);
  read_vibration(r, s.world.vibration);
  s.world.seed = world_seed_of(s.seed);

  s.chain = ChainParams::xy_table();
  read_chain(r, s.chain);
  s.chain = chain_params(s);

  // The blocks' own checks: construct the world and the chain once.
  try {
    const World w(s.world, s.duration_s);
    (void)w;
  } catch (const std::exception& e) {
    throw ScenarioError(origin + ": world: " + e.what());
  }
  uint32_t per_channel = 0;
  try {
    const Chain c(s.chain);
    per_channel = c.schedule().samples_per_channel(0);
    for (int ch = 1; ch < kNumCarriers * kNumPhotodiodes; ++ch) {
      if (c.schedule().samples_per_channel(ch) != per_channel) per_channel = 0;
    }
  } catch (const std::exception& e) {
    throw ScenarioError(origin + ": chain: " + e.what());
  }
  if (s.world.led[0].lit && s.world.led[1].lit) check_carrier_spacing(r, s);
  read_firmware(r, s.firmware, origin, static_cast<uint8_t>(std::min<uint32_t>(per_channel, 64)));
  read_accuracy(r, s.accuracy);
  try {
    (void)firmware_setup(s);  // the calibration and the firmware's own range checks
  } catch (const ScenarioError& e) {
    throw ScenarioError(origin + ": firmware: " + e.what());
  }
  return s;
}

Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ScenarioError(path + ": is a folder, not a scenario file (expected a .toml file)");
  }
  std::string text;
  try {
    text = read_input_file(path, "scenario file");
  } catch (const InputFileError& e) {
    throw ScenarioError(e.what());
  }
  return parse_scenario(text, path, overrides);
}

}  // namespace hc::sim
