#include "sim/calibration_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>

#include "dsp/estimator_ref.hpp"
#include "sim/input_file.hpp"

namespace hc::sim {

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kAxisNames[2] = {"phi", "psi"};
const char* const kCoeffNames[5] = {"a1", "a2", "a3", "a4", "b"};

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::array<double, 10> flat(const Eq1Coeffs& c) {
  return {c.phi.a1, c.phi.a2, c.phi.a3, c.phi.a4, c.phi.b,
          c.psi.a1, c.psi.a2, c.psi.a3, c.psi.a4, c.psi.b};
}

std::array<int32_t, 10> flat_q24(const fw::CarrierCalibration& c) {
  return {c.phi.a1, c.phi.a2, c.phi.a3, c.phi.a4, c.phi.b,
          c.psi.a1, c.psi.a2, c.psi.a3, c.psi.a4, c.psi.b};
}

est::AxisCoeffsRef axis_from(const double* v) {
  est::AxisCoeffsRef a;
  a.a1 = v[0];
  a.a2 = v[1];
  a.a3 = v[2];
  a.a4 = v[3];
  a.b = v[4];
  return a;
}

fw::AxisCoeffs axis_q24_from(const int32_t* v) {
  fw::AxisCoeffs a = {v[0], v[1], v[2], v[3], v[4]};
  return a;
}

// A configuration with only the given carriers' coefficients (the others zero), so that
// fw::check_config judges exactly those with Z.
fw::PipelineConfig config_for_check(int32_t z_um) {
  fw::PipelineConfig c = fw::default_config();
  const fw::AxisCoeffs zero = {0, 0, 0, 0, 0};
  for (uint8_t k = 0; k < fw::kCarriers; ++k) c.cal[k].phi = c.cal[k].psi = zero;
  c.z_um = z_um;
  return c;
}

std::string config_refusal(uint8_t rc, uint8_t bad, int32_t z_um) {
  switch (rc) {
    case fw::kCheckBadHeight:
      return "Z = " + std::to_string(z_um) + " um is not > 0";
    case fw::kCheckOutputOverflow:
      return "with Z = " + std::to_string(z_um) + " um, carrier " + std::to_string(bad) +
             "'s coefficients could make |X| + |Y| exceed the firmware's int32 micrometres "
             "(fw::check_config: the sum of |coefficients| times Z must stay below 2147 m)";
    default:
      return "fw::check_config refused the configuration (code " + std::to_string(rc) + ")";
  }
}

}  // namespace

fw::CarrierCalibration coeffs_to_q24(const Eq1Coeffs& c, int carrier) {
  const auto v = flat(c);
  int64_t raw[10];
  for (size_t i = 0; i < 10; ++i) raw[i] = est::coeff_raw_q24(v[i]);
  uint8_t bad = 0;
  if (fw::check_coefficients(raw, fw::kCoeffsPerCarrier, &bad) != fw::kCheckOk) {
    throw CalibrationFitError("carrier " + std::to_string(carrier) + " " + kAxisNames[bad / 5] +
                              " " + kCoeffNames[bad % 5] + " = " + num(v[bad]) +
                              " does not fit the firmware's Q7.24 range [-128, 128): are x_m, y_m "
                              "in metres and s_phi, s_psi ratios in [-1, 1]?");
  }
  int32_t q[10];
  for (size_t i = 0; i < 10; ++i) q[i] = static_cast<int32_t>(raw[i]);
  fw::CarrierCalibration out;
  out.phi = axis_q24_from(q);
  out.psi = axis_q24_from(q + 5);
  return out;
}

std::string calibration_refusal(const fw::CarrierCalibration& q24, int carrier, int32_t z_um) {
  fw::PipelineConfig cfg = config_for_check(z_um);
  cfg.cal[carrier] = q24;
  uint8_t bad = 0;
  const uint8_t rc = fw::check_config(cfg, &bad);
  return rc == fw::kCheckOk ? std::string() : config_refusal(rc, bad, z_um);
}

// -------------------------------------------------------------------------------------------
// Calibration file
// -------------------------------------------------------------------------------------------

namespace {

nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json stats_json(const ErrorStats& s) {
  return {{"points", s.points},
          {"mean_m", number_or_null(s.mean_m)},
          {"sigma_x_m", number_or_null(s.sigma_x_m)},
          {"sigma_y_m", number_or_null(s.sigma_y_m)},
          {"rms_m", number_or_null(s.rms_m)},
          {"max_m", number_or_null(s.max_m)},
          {"bias_x_m", number_or_null(s.bias_x_m)},
          {"bias_y_m", number_or_null(s.bias_y_m)}};
}

nlohmann::json axis_json(const est::AxisCoeffsRef& a) {
  return {{"a1", a.a1}, {"a2", a.a2}, {"a3", a.a3}, {"a4", a.a4}, {"b", a.b}};
}

// Field access with messages naming the JSON path.
const nlohmann::json& field(const nlohmann::json& j, const std::string& key,
                            const std::string& path) {
  if (!j.is_object()) throw CalibrationError(path + " must be a JSON object");
  const auto it = j.find(key);
  if (it == j.end()) {
    throw CalibrationError("missing field " + path + "." + key +
                           " (docs/calibration.md lists the format)");
  }
  return *it;
}

int64_t get_int(const nlohmann::json& j, const std::string& path) {
  if (!j.is_number_integer()) throw CalibrationError(path + " must be an integer, not " + j.dump());
  return j.get<int64_t>();
}

double get_double(const nlohmann::json& j, const std::string& path, bool null_is_nan = false) {
  if (null_is_nan && j.is_null()) return kNaN;
  if (!j.is_number()) throw CalibrationError(path + " must be a number, not " + j.dump());
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw CalibrationError(path + " is not finite");
  return v;
}

ErrorStats stats_from(const nlohmann::json& j, const std::string& path) {
  ErrorStats s;
  const int64_t n = get_int(field(j, "points", path), path + ".points");
  if (n < 0) throw CalibrationError(path + ".points must be >= 0");
  s.points = static_cast<size_t>(n);
  s.mean_m = get_double(field(j, "mean_m", path), path + ".mean_m", true);
  s.sigma_x_m = get_double(field(j, "sigma_x_m", path), path + ".sigma_x_m", true);
  s.sigma_y_m = get_double(field(j, "sigma_y_m", path), path + ".sigma_y_m", true);
  s.rms_m = get_double(field(j, "rms_m", path), path + ".rms_m", true);
  s.max_m = get_double(field(j, "max_m", path), path + ".max_m", true);
  s.bias_x_m = get_double(field(j, "bias_x_m", path), path + ".bias_x_m", true);
  s.bias_y_m = get_double(field(j, "bias_y_m", path), path + ".bias_y_m", true);
  return s;
}

}  // namespace

nlohmann::json calibration_to_json(const CalibrationFile& f) {
  nlohmann::json carriers = nlohmann::json::array();
  for (const CarrierCalibrationFit& c : f.carriers) {
    const auto q = flat_q24(c.q24);
    nlohmann::json fit = {
        {"method", c.method},
        {"iterations", c.iterations},
        {"converged", c.converged},
        {"excluded_frames", c.excluded},
        {"train", stats_json(c.train)},
        {"held_out", stats_json(c.held_out)},
        {"least_squares",
         {{"train", stats_json(c.ls_train)}, {"held_out", stats_json(c.ls_held_out)}}}};
    carriers.push_back(
        {{"carrier", c.carrier},
         {"phi", axis_json(c.coeffs.phi)},
         {"psi", axis_json(c.coeffs.psi)},
         {"q24",
          {{"phi", {q[0], q[1], q[2], q[3], q[4]}}, {"psi", {q[5], q[6], q[7], q[8], q[9]}}}},
         {"fit", fit}});
  }
  return {{"format", kCalibrationFormat},
          {"format_version", f.format_version},
          {"source", f.source},
          {"z_um", f.z_um},
          {"carriers", carriers}};
}

CalibrationFile calibration_from_json(const nlohmann::json& j, const std::string& where) {
  try {
    if (!j.is_object()) throw CalibrationError("the file must hold a JSON object");
    const nlohmann::json& fmt = field(j, "format", "");
    if (!fmt.is_string() || fmt.get<std::string>() != kCalibrationFormat) {
      throw CalibrationError("\"format\" is " + fmt.dump() + ", not \"" + kCalibrationFormat +
                             "\": this is not a HyperCube calibration file");
    }
    CalibrationFile f;
    const int64_t v = get_int(field(j, "format_version", ""), "format_version");
    if (v != kCalibrationFormatVersion) {
      throw CalibrationError("format_version " + std::to_string(v) +
                             " is not supported (this build reads " +
                             std::to_string(kCalibrationFormatVersion) +
                             "): recalibrate with this build's `hypercube calibrate`, or use the "
                             "build that wrote it");
    }
    f.format_version = static_cast<int>(v);
    if (j.contains("source")) f.source = j["source"];
    const int64_t z = get_int(field(j, "z_um", ""), "z_um");
    if (z <= 0 || z > fx::kInt32Max) {
      throw CalibrationError("z_um = " + std::to_string(z) + " is outside 1 .. 2147483647 um");
    }
    f.z_um = static_cast<int32_t>(z);
    const nlohmann::json& cs = field(j, "carriers", "");
    if (!cs.is_array() || cs.empty()) {
      throw CalibrationError("carriers must be a non-empty array");
    }
    fw::PipelineConfig cfg = config_for_check(f.z_um);
    for (size_t i = 0; i < cs.size(); ++i) {
      const std::string p = "carriers[" + std::to_string(i) + "]";
      const nlohmann::json& c = cs[i];
      CarrierCalibrationFit out;
      const int64_t k = get_int(field(c, "carrier", p), p + ".carrier");
      if (k < 0 || k >= fw::kCarriers) {
        throw CalibrationError(p + ".carrier = " + std::to_string(k) + " is not 0 or 1");
      }
      out.carrier = static_cast<int>(k);
      for (const auto& prev : f.carriers) {
        if (prev.carrier == out.carrier) {
          throw CalibrationError(p + ": carrier " + std::to_string(k) + " appears twice");
        }
      }
      double d[10];
      int32_t q[10];
      const nlohmann::json& q24 = field(c, "q24", p);
      for (int a = 0; a < 2; ++a) {
        const std::string ap = p + "." + kAxisNames[a];
        const nlohmann::json& axis = field(c, kAxisNames[a], p);
        const nlohmann::json& qa = field(q24, kAxisNames[a], p + ".q24");
        const std::string qp = p + ".q24." + kAxisNames[a];
        if (!qa.is_array() || qa.size() != 5) {
          throw CalibrationError(qp + " must be an array of 5 integers (a1, a2, a3, a4, b)");
        }
        for (int m = 0; m < 5; ++m) {
          const int idx = 5 * a + m;
          d[idx] = get_double(field(axis, kCoeffNames[m], ap), ap + "." + kCoeffNames[m]);
          const std::string qm = qp + "[" + std::to_string(m) + "]";
          const int64_t qv = get_int(qa[static_cast<size_t>(m)], qm);
          int32_t q32 = 0;
          if (fw::coeff_from_raw_q24(qv, &q32) != fw::kCheckOk) {
            throw CalibrationError(qm + " = " + std::to_string(qv) +
                                   " overflows the firmware's Q7.24 (int32) coefficients");
          }
          const int64_t expect = est::coeff_raw_q24(d[idx]);
          if (fw::coeff_from_raw_q24(expect, &q32) != fw::kCheckOk) {
            throw CalibrationError(ap + "." + kCoeffNames[m] + " = " + num(d[idx]) +
                                   " overflows the firmware's Q7.24 range [-128, 128)");
          }
          if (expect != qv) {
            throw CalibrationError(qm + " = " + std::to_string(qv) + " but round(" + ap + "." +
                                   kCoeffNames[m] + " 2^24) = " + std::to_string(expect) +
                                   ": the doubles and the fixed-point coefficients disagree "
                                   "(edited by hand?); recalibrate or correct one of them");
          }
          q[idx] = static_cast<int32_t>(qv);
        }
      }
      out.coeffs.phi = axis_from(d);
      out.coeffs.psi = axis_from(d + 5);
      out.q24.phi = axis_q24_from(q);
      out.q24.psi = axis_q24_from(q + 5);
      if (c.contains("fit")) {
        const nlohmann::json& fit = c["fit"];
        const std::string fp = p + ".fit";
        const nlohmann::json& m = field(fit, "method", fp);
        if (!m.is_string()) throw CalibrationError(fp + ".method must be a string");
        out.method = m.get<std::string>();
        out.iterations =
            static_cast<int>(get_int(field(fit, "iterations", fp), fp + ".iterations"));
        if (fit.contains("converged")) {
          if (!fit["converged"].is_boolean()) {
            throw CalibrationError(fp + ".converged must be true or false");
          }
          out.converged = fit["converged"].get<bool>();
        }
        if (fit.contains("excluded_frames")) {
          const int64_t e = get_int(fit["excluded_frames"], fp + ".excluded_frames");
          if (e < 0) throw CalibrationError(fp + ".excluded_frames must be >= 0");
          out.excluded = static_cast<size_t>(e);
        }
        out.train = stats_from(field(fit, "train", fp), fp + ".train");
        out.held_out = stats_from(field(fit, "held_out", fp), fp + ".held_out");
        if (fit.contains("least_squares")) {
          const nlohmann::json& ls = fit["least_squares"];
          out.ls_train =
              stats_from(field(ls, "train", fp + ".least_squares"), fp + ".least_squares.train");
          out.ls_held_out = stats_from(field(ls, "held_out", fp + ".least_squares"),
                                       fp + ".least_squares.held_out");
        }
      } else {
        out.method = "";
      }
      cfg.cal[out.carrier] = out.q24;
      f.carriers.push_back(out);
    }
    std::sort(f.carriers.begin(), f.carriers.end(),
              [](const CarrierCalibrationFit& a, const CarrierCalibrationFit& b) {
                return a.carrier < b.carrier;
              });
    uint8_t bad = 0;
    const uint8_t rc = fw::check_config(cfg, &bad);
    if (rc != fw::kCheckOk) {
      throw CalibrationError("the firmware would refuse this calibration: " +
                             config_refusal(rc, bad, f.z_um));
    }
    return f;
  } catch (const CalibrationError& e) {
    throw CalibrationError(where + ": " + e.what());
  } catch (const nlohmann::json::exception& e) {
    throw CalibrationError(where + ": " + e.what());
  }
}

CalibrationFile load_calibration_file(const std::string& path) {
  std::string text;
  try {
    text = read_input_file(path, "calibration file");
  } catch (const InputFileError& e) {
    throw CalibrationError(std::string(e.what()) + " (`hypercube calibrate` writes one)");
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw CalibrationError(path + ": not a JSON calibration file (" + e.what() + ")");
  }
  return calibration_from_json(j, path);
}

void apply_calibration(const CalibrationFile& f, fw::PipelineConfig& cfg) {
  fw::PipelineConfig c = cfg;
  for (const CarrierCalibrationFit& k : f.carriers) {
    if (k.carrier < 0 || k.carrier >= fw::kCarriers) {
      throw CalibrationError("calibration: carrier " + std::to_string(k.carrier) +
                             " does not exist (0 or 1)");
    }
    c.cal[k.carrier] = k.q24;
  }
  uint8_t bad = 0;
  const uint8_t rc = fw::check_config(c, &bad);
  if (rc != fw::kCheckOk) {
    throw CalibrationError("calibration: " + config_refusal(rc, bad, c.z_um));
  }
  cfg = c;
}

}  // namespace hc::sim
