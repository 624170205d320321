#include "sim/firmware_setup.hpp"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "dsp/estimator_ref.hpp"
#include "dsp/synthesis.hpp"
#include "sim/calibration_file.hpp"
#include "sim/eq1_fit.hpp"
#include "sim/scenario_error.hpp"
#include "sim/vector_set.hpp"

namespace hc::sim {

static_assert(fw::kCarriers == kNumCarriers, "the firmware demodulates the chain's carriers");

namespace {

fw::AxisCoeffs axis_q24(const est::AxisCoeffsRef& a, const std::string& what) {
  const int64_t raw[5] = {est::coeff_raw_q24(a.a1), est::coeff_raw_q24(a.a2),
                          est::coeff_raw_q24(a.a3), est::coeff_raw_q24(a.a4),
                          est::coeff_raw_q24(a.b)};
  int32_t q[5];
  for (int i = 0; i < 5; ++i) {
    if (fw::coeff_from_raw_q24(raw[i], &q[i]) != fw::kCheckOk) {
      throw ScenarioError(what + ": coefficient " + std::to_string(i + 1) +
                          " does not fit the firmware's Q7.24 range [-128, 128)");
    }
  }
  return {q[0], q[1], q[2], q[3], q[4]};
}

nlohmann::json axis_json(const fw::AxisCoeffs& a) {
  return nlohmann::json::array({a.a1, a.a2, a.a3, a.a4, a.b});
}

int64_t get_int(const nlohmann::json& j, const std::string& key, const std::string& where,
                int64_t lo, int64_t hi) {
  if (!j.contains(key) || !j.at(key).is_number_integer()) {
    throw vec::VectorSetError(where + "." + key + ": missing or not an integer");
  }
  const int64_t v = j.at(key).get<int64_t>();
  if (v < lo || v > hi) {
    throw vec::VectorSetError(where + "." + key + " = " + std::to_string(v) + " is outside [" +
                              std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return v;
}

fw::AxisCoeffs axis_from_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 5) {
    throw vec::VectorSetError(where + ": expected an array of 5 Q7.24 integers (a1..a4, b)");
  }
  int32_t q[5];
  for (size_t i = 0; i < 5; ++i) {
    if (!j[i].is_number_integer()) {
      throw vec::VectorSetError(where + "[" + std::to_string(i) + "]: not an integer");
    }
    const int64_t v = j[i].get<int64_t>();
    if (fw::coeff_from_raw_q24(v, &q[i]) != fw::kCheckOk) {
      throw vec::VectorSetError(where + "[" + std::to_string(i) + "] = " + std::to_string(v) +
                                " overflows Q7.24 (int32)");
    }
  }
  return {q[0], q[1], q[2], q[3], q[4]};
}

const char* check_name(uint8_t code) {
  switch (code) {
    case fw::kCheckCoeffOverflow:
      return "a coefficient overflows Q7.24";
    case fw::kCheckBadHeight:
      return "the height Z must be > 0";
    case fw::kCheckBadSatCode:
      return "sat_code must be 1..1023";
    case fw::kCheckOutputOverflow:
      return "the coefficients times Z could overflow the int32 um position";
    case fw::kCheckBadCount:
      return "expected_count exceeds 64 conversions per channel";
    default:
      return "rejected";
  }
}

}  // namespace

uint32_t heading_turns_from_urad(int64_t heading_urad) {
  static constexpr double kTurnsPerUrad = 4294967296.0 / 6283185.307179586;  // 2^32 / (2 pi 1e6)
  const int64_t t = std::llround(static_cast<double>(heading_urad) * kTurnsPerUrad);
  return static_cast<uint32_t>(static_cast<uint64_t>(t));  // modulo 2^32
}

FirmwareSetup make_firmware_setup(const FirmwareParams& p, double z_m,
                                  const double (&led_xy_m)[fw::kCarriers][2],
                                  const std::string& name) {
  FirmwareSetup f;
  f.config = fw::default_config();
  fw::PipelineConfig& c = f.config;
  if (!(z_m > 0 && z_m < 2000)) {
    throw ScenarioError(name + ": firmware.z_m = " + std::to_string(z_m) +
                        " m: the known height must be > 0 and < 2000 m (by default it is the "
                        "first LED's height above the sensor's path)");
  }
  c.z_um = static_cast<int32_t>(std::llround(z_m * 1e6));
  c.min_sum = p.min_sum;
  c.sat_code = p.sat_code;
  c.expected_count = p.expected_count;
  if (p.calibration.empty() || p.calibration == "geometric") {
    const Eq1Coeffs g = geometric_calibration(p.geometric_half_angle_deg);
    for (int k = 0; k < fw::kCarriers; ++k) {
      c.cal[k].phi = axis_q24(g.phi, "firmware.calibration (geometric)");
      c.cal[k].psi = axis_q24(g.psi, "firmware.calibration (geometric)");
    }
    char buf[96];
    std::snprintf(buf, sizeof buf, "geometric (cosine sensitivity, within %g deg)",
                  p.geometric_half_angle_deg);
    f.calibration_source = buf;
  } else {
    try {
      const CalibrationFile cal = load_calibration_file(p.calibration_path);
      apply_calibration(cal, c);
    } catch (const CalibrationError& e) {
      throw ScenarioError(name + ": firmware.calibration: " + e.what());
    }
    f.calibration_source = p.calibration;
  }
  uint8_t bad = 0;
  const uint8_t rc = fw::check_config(c, &bad);
  if (rc != fw::kCheckOk) {
    throw ScenarioError(name + ": the firmware would refuse this configuration: " + check_name(rc) +
                        " (carrier " + std::to_string(bad) + ")");
  }
  for (int k = 0; k < fw::kCarriers; ++k) {
    f.led_xy_um[k][0] = std::llround(led_xy_m[k][0] * 1e6);
    f.led_xy_um[k][1] = std::llround(led_xy_m[k][1] * 1e6);
  }
  return f;
}

nlohmann::json firmware_setup_to_json(const FirmwareSetup& f) {
  const fw::PipelineConfig& c = f.config;
  nlohmann::json cal = nlohmann::json::array();
  for (int k = 0; k < fw::kCarriers; ++k) {
    cal.push_back({{"phi_q24", axis_json(c.cal[k].phi)}, {"psi_q24", axis_json(c.cal[k].psi)}});
  }
  nlohmann::json led = nlohmann::json::array();
  for (int k = 0; k < fw::kCarriers; ++k) led.push_back({f.led_xy_um[k][0], f.led_xy_um[k][1]});
  return {{"core", "firmware/core/frame_pipeline.hpp"},
          {"calibration_source", f.calibration_source},
          {"calibration", cal},
          {"z_um", c.z_um},
          {"min_sum", c.min_sum},
          {"sat_code", c.sat_code},
          {"expected_count", c.expected_count},
          {"led_xy_um", led},
          {"heading", "the truth heading at the frame's centre (motion capture), Q0.32 turns"}};
}

FirmwareSetup firmware_setup_from_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw vec::VectorSetError(where + ": expected an object");
  FirmwareSetup f;
  f.config = fw::default_config();
  fw::PipelineConfig& c = f.config;
  c.z_um = static_cast<int32_t>(get_int(j, "z_um", where, 1, fx::kInt32Max));
  c.min_sum = static_cast<uint16_t>(get_int(j, "min_sum", where, 0, 65535));
  c.sat_code = static_cast<uint16_t>(get_int(j, "sat_code", where, 1, fw::kAdcMax));
  c.expected_count =
      static_cast<uint8_t>(get_int(j, "expected_count", where, 0, fw::kMaxConversionsPerChannel));
  if (!j.contains("calibration") || !j.at("calibration").is_array() ||
      j.at("calibration").size() != static_cast<size_t>(fw::kCarriers)) {
    throw vec::VectorSetError(where + ".calibration: expected one object per carrier (2)");
  }
  for (int k = 0; k < fw::kCarriers; ++k) {
    const nlohmann::json& cj = j.at("calibration")[static_cast<size_t>(k)];
    const std::string w = where + ".calibration[" + std::to_string(k) + "]";
    if (!cj.is_object() || !cj.contains("phi_q24") || !cj.contains("psi_q24")) {
      throw vec::VectorSetError(w + ": expected phi_q24 and psi_q24");
    }
    c.cal[k].phi = axis_from_json(cj.at("phi_q24"), w + ".phi_q24");
    c.cal[k].psi = axis_from_json(cj.at("psi_q24"), w + ".psi_q24");
  }
  const nlohmann::json* led = j.contains("led_xy_um") ? &j.at("led_xy_um") : nullptr;
  if (led == nullptr || !led->is_array() || led->size() != static_cast<size_t>(fw::kCarriers)) {
    throw vec::VectorSetError(where + ".led_xy_um: expected [[x, y], [x, y]] (um)");
  }
  for (size_t k = 0; k < static_cast<size_t>(fw::kCarriers); ++k) {
    const nlohmann::json& p = (*led)[k];
    if (!p.is_array() || p.size() != 2 || !p[0].is_number_integer() || !p[1].is_number_integer()) {
      throw vec::VectorSetError(where + ".led_xy_um[" + std::to_string(k) +
                                "]: expected [x, y] integers (um)");
    }
    f.led_xy_um[k][0] = p[0].get<int64_t>();
    f.led_xy_um[k][1] = p[1].get<int64_t>();
  }
  f.calibration_source = j.contains("calibration_source") && j.at("calibration_source").is_string()
                             ? j.at("calibration_source").get<std::string>()
                             : "";
  uint8_t bad = 0;
  const uint8_t rc = fw::check_config(c, &bad);
  if (rc != fw::kCheckOk) {
    throw vec::VectorSetError(where + ": the firmware would refuse this configuration: " +
                              check_name(rc) + " (carrier " + std::to_string(bad) + ")");
  }
  return f;
}

}  // namespace hc::sim
