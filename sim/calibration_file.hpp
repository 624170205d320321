// The calibration file (docs/calibration.md): what `hypercube calibrate` writes and a scenario's
// firmware.calibration or --calibration reads: per carrier the Eq. 1 coefficients as doubles and
// as the firmware's Q7.24, with the fit's statistics. Its JSON, loading it (the one file read) and
// applying it to a firmware configuration. The fit itself is sim/calibrate.hpp.
#ifndef HC_SIM_CALIBRATION_FILE_HPP
#define HC_SIM_CALIBRATION_FILE_HPP

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "firmware/core/frame_pipeline.hpp"
#include "sim/eq1_fit.hpp"

namespace hc::sim {

// Bad input: the message names the file, line, column or JSON field, what is wrong and what to do.
class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// The input was read, but the fit cannot be made or used (`hypercube calibrate` exits 1).
class CalibrationFitError : public CalibrationError {
 public:
  using CalibrationError::CalibrationError;
};

static const int kCalibrationFormatVersion = 1;
static const char* const kCalibrationFormat = "hypercube-calibration";
// Error statistics of a calibration on a set of points (sim/calibrate.hpp error_stats), metres.
struct ErrorStats {
  size_t points = 0;
  double mean_m = 0, sigma_x_m = 0, sigma_y_m = 0, rms_m = 0, max_m = 0;
  double bias_x_m = 0, bias_y_m = 0;  // mean X and Y errors
};
// One carrier of a calibration file.
struct CarrierCalibrationFit {
  int carrier = 0;
  Eq1Coeffs coeffs;              // double
  fw::CarrierCalibration q24{};  // est::coeff_raw_q24 of coeffs (the firmware's Q7.24)
  std::string method = "irls-mean-euclidean";
  int iterations = 0;
  bool converged = false;
  size_t excluded = 0;
  ErrorStats train, held_out;        // of coeffs
  ErrorStats ls_train, ls_held_out;  // of the least-squares start, for comparison
};

struct CalibrationFile {
  int format_version = kCalibrationFormatVersion;
  nlohmann::json source = nlohmann::json::object();  // input kind, path, counts, options
  int32_t z_um = 0;
  std::vector<CarrierCalibrationFit> carriers;  // ascending carrier, no duplicates
};

// Q7.24 of one carrier's coefficients; throws CalibrationFitError naming the coefficient
// ("carrier 0 phi a2 = 300.5 does not fit Q7.24 [-128, 128)") when fw::check_coefficients
// refuses it.
fw::CarrierCalibration coeffs_to_q24(const Eq1Coeffs& c, int carrier);

// "" if the firmware accepts carrier `carrier`'s coefficients `q24` with Z = z_um (the other
// carrier's coefficients zero), else why not (fw::check_config, in words).
std::string calibration_refusal(const fw::CarrierCalibration& q24, int carrier, int32_t z_um);

// The calibration file's JSON (docs/calibration.md) and back. from_json validates everything
// load_calibration_file lists; `where` prefixes its messages.
nlohmann::json calibration_to_json(const CalibrationFile& f);
CalibrationFile calibration_from_json(const nlohmann::json& j, const std::string& where);

// Reads and validates a calibration file. Throws CalibrationError: unreadable, not JSON, wrong
// "format", format_version other than 1 (naming both), a missing or mistyped field (named by its
// path, e.g. carriers[0].psi.a3), non-finite coefficients, q24 not equal to the rounding of the
// doubles, Q7.24 overflow, carrier out of range or repeated, or a configuration fw::check_config
// refuses with the file's z_um.
CalibrationFile load_calibration_file(const std::string& path);

// Sets cfg.cal[k] (the Q7.24 coefficients) for each carrier the file has; the other carriers,
// z_um and the thresholds are left as they are. Throws CalibrationError if fw::check_config then
// refuses the configuration (e.g. cfg.z_um far larger than the file's).
void apply_calibration(const CalibrationFile& f, fw::PipelineConfig& cfg);

}  // namespace hc::sim

#endif  // HC_SIM_CALIBRATION_FILE_HPP
