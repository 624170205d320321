// Calibration of the paper's Eq. 1 (Sensors 2017, 17, 2518, §5.1): per carrier, the ten
// coefficients of
//   r_phi = a1 S_phi^2 + a2 S_phi + a3 S_psi^2 + a4 S_psi + b = -X_s / Z   (and r_psi = -Y_s / Z)
// fitted to ground truth by minimising the MEAN EUCLIDEAN position error
//   J(c) = (1/n) sum_i sqrt((X^_i - X_i)^2 + (Y^_i - Y_i)^2),   X^ = -Z r_phi, Y^ = -Z r_psi,
// as the paper did with MATLAB's fminunc. (X_s, Y_s) is the sensor's offset from the LED in the
// sensor frame (sensor minus LED), Z the known LED height above the sensor.
//
// Method (docs/calibration.md): start from the closed-form least squares of Eq. 1
// (sim/eq1_fit.hpp, eq1_least_squares), then iteratively reweighted least squares. The model is
// linear in the coefficients, so with weights w_i = 1 / max(e_i, eps) (e_i the point's Euclidean
// error, both axes sharing the weight) each step is two weighted linear least-squares problems;
// this is the majorise-minimise (Weiszfeld) iteration of the Huber-smoothed J (smoothing radius
// eps = 1 um, the firmware's output LSB), so the smoothed objective never increases. Stop when J
// decreases by less than rel_tol J in an iteration, or after max_iterations; the best iterate
// (lowest J) is returned.
//
// Held-out data: the points (in time order) are cut into contiguous blocks of block_points; block
// j is held out when floor((j + 1) f) > floor(j f), f = the held-out fraction (f = 0.2: blocks 4,
// 9, 14, ...). Contiguous blocks, because the residuals are autocorrelated (the paper's Fig. 14):
// held-out points interleaved one by one with training points would be nearly training points.
//
// Pure. The calibration file it writes (JSON, load, apply) is sim/calibration_file.hpp. Errors:
// CalibrationError (bad input: the message names the file, line, column or JSON field, what is
// wrong and what to do) and its subclass CalibrationFitError (input readable but not fittable or
// not representable by the firmware: too few points, rank-deficient, Q7.24 overflow).
#ifndef HC_SIM_CALIBRATE_HPP
#define HC_SIM_CALIBRATE_HPP

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "firmware/core/frame_pipeline.hpp"
#include "sim/calibration_file.hpp"
#include "sim/eq1_fit.hpp"

namespace hc::vec {
class VectorSet;
}

namespace hc::sim {

// A fit needs at least this many usable points (training part) per carrier.
static const size_t kMinCalibrationPoints = 10;
// ... whose reference positions span at least this much (metres) along each sensor-frame axis: a
// recording of a sensor that did not move over an area (e.g. a static run, where the ratios vary
// by noise alone) would "fit" any position exactly and mean nothing elsewhere.
static const double kMinCalibrationSpanM = 0.01;

// One observation: the firmware's ratios and the ground truth it should give.
struct CalPoint {
  double s_phi = 0, s_psi = 0;  // difference over sum, |S| <= 1
  double x_m = 0, y_m = 0;      // X_s, Y_s: sensor minus LED, sensor frame, metres
  double z_m = 0;               // LED height above the sensor, metres (> 0)
  // The position the calibration in use gave (the frame's own X_s, Y_s), NaN when not known.
  double use_x_m = std::numeric_limits<double>::quiet_NaN();
  double use_y_m = std::numeric_limits<double>::quiet_NaN();
};

// One carrier's points in time order.
struct CalData {
  int carrier = 0;
  std::vector<CalPoint> points;
  size_t excluded = 0;  // frames left out (vector set: firmware flags != 0)
};

// What an input gave: its carriers, ascending (a recorded CSV: those with at least one row; a
// vector set: every carrier, with its excluded frames counted), and the Z the firmware should run
// with (z_um of the calibration file).
struct CalInput {
  std::string kind;  // "recorded-csv" or "vector-set"
  std::vector<CalData> carriers;
  int32_t z_um = 0;
  size_t rows = 0;  // data rows (CSV) or frames (vector set) read
};

// Recorded CSV (docs/calibration.md): '#' comment lines and blank lines allowed; a header naming
// the columns; required s_phi, s_psi, x_m, y_m; optional t_s, z_m, carrier (default 0); other
// columns ignored. Per-row z_m is used when present; z_m_default (--z-m) is used otherwise and
// is then required. The file's z_um is z_m_default if given, else the mean of the z_m column.
// Throws CalibrationError "origin:line: column 'x_m': ..." (missing column, field count,
// non-number, NaN/inf, |S| > 1, z <= 0, bad carrier).
CalInput parse_recorded_csv(const std::string& text, const std::string& origin,
                            std::optional<double> z_m_default);

// A vector set (sim/vector_set.hpp) with frames.csv: per frame and carrier the firmware's
// S_phi, S_psi (Q2.29) and the target (X_s, Y_s) = R(-heading) (truth_xy - led_xy), Z the
// manifest firmware object's z_um. Frames with flags != 0 are excluded (counted).
CalInput calibration_input_from_vector_set(const vec::VectorSet& set);

// Deterministic held-out split (see above): indices into [0, n), both ascending and disjoint.
struct CalSplit {
  std::vector<size_t> train, held_out;
};
CalSplit holdout_split(size_t n, double fraction, size_t block_points = 50);

// Error statistics of a calibration on points idx (metres). sigma_* are sample standard
// deviations (n - 1) of the X and Y errors, rms = sqrt(mean e^2), e the Euclidean error.
// Figures are NaN when points == 0 (sigma_* also when points == 1).
ErrorStats error_stats(const Eq1Coeffs& c, const std::vector<CalPoint>& pts,
                       const std::vector<size_t>& idx);
// The same statistics of given errors (estimate minus reference per axis, metres).
ErrorStats error_stats_of(const std::vector<double>& ex, const std::vector<double>& ey);
// The objective J on points idx.
double mean_euclidean_error(const Eq1Coeffs& c, const std::vector<CalPoint>& pts,
                            const std::vector<size_t>& idx);

struct FitOptions {
  int max_iterations = 1000;
  double rel_tol = 1e-10;  // stop when J_prev - J < rel_tol J_prev
  double eps_m = 1e-6;     // IRLS smoothing radius: weights 1 / max(e, eps)
  // Called after each iteration with (iteration, J in metres).
  std::function<void(int, double)> progress;
};

struct FitResult {
  Eq1Coeffs coeffs;         // IRLS result
  Eq1Coeffs least_squares;  // the starting point
  int iterations = 0;
  bool converged = false;                 // false: stopped at max_iterations
  double initial_mean_m = 0, mean_m = 0;  // J of least_squares and of coeffs on the fit points
};

// Fits Eq. 1 on points idx. Throws CalibrationFitError for fewer than kMinCalibrationPoints
// points, reference positions spanning less than kMinCalibrationSpanM along X or Y, or
// rank-deficient regressors (e.g. every point on one line of the (S_phi, S_psi) plane).
FitResult fit_mean_euclidean(const std::vector<CalPoint>& pts, const std::vector<size_t>& idx,
                             const FitOptions& o = FitOptions());

// The whole procedure for one carrier: split, fit on the training part, statistics on both,
// Q7.24 conversion and fw::check_config with z_um (CalibrationFitError if refused).
CarrierCalibrationFit calibrate_carrier(const CalData& d, int32_t z_um, double holdout_fraction,
                                        size_t block_points, const FitOptions& o = FitOptions());

}  // namespace hc::sim

#endif  // HC_SIM_CALIBRATE_HPP
