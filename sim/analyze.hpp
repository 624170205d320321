// Accuracy of position estimates against ground truth (docs/analyze.md; the paper's §5.2.6 and its
// Figs. 13-15): residuals, bias, standard deviation per axis, RMS, the Euclidean error's mean,
// median, 95th percentile and maximum, the normalised autocorrelation of the residuals per axis
// (Fig. 14) and their histograms beside the Gaussian of the same mean and sigma (Fig. 15).
//
// Pure computation, no file access: inputs are in-memory tables (a vector set's frames and
// truth) or the text of a recorded run; outputs are structs and the JSON summary.
// tools/analyze_cmd.cpp reads the files, writes the summary and draws the plots
// (docs/analyze.md).
//
// Definitions (all in metres here; the JSON summary and the printed table are in millimetres):
//   residual        e = estimate - truth per axis; Euclidean error |e| = hypot(e_x, e_y).
//   bias            mean of e per axis.
//   sigma           sample standard deviation of e about its mean, denominator N - 1 (MATLAB's
//                   std, the paper's tool: it calibrated with fminunc and reports sigma_X,
//                   sigma_Y of the errors).
//   rms (per axis)  sqrt(mean e^2), about zero: includes the bias.
//   rms (2-D)       sqrt(mean (e_x^2 + e_y^2)).
//   percentile p    nearest rank: the smallest sample with at least p % of the samples <= it,
//                   sorted[ceil(p N / 100) - 1] (sorted[0] for p = 0). Always a sample value,
//                   no interpolation, so it is exact and reproducible.
//   autocorrelation r(k) = sum over samples i with i + k also a sample of d_i d_{i+k} / sum d_i^2,
//                   d = e - bias, k a lag on the sample grid (frame number; a recorded run's
//                   row number), k = 0..K, lag k dt seconds. The biased (1/N) estimator of
//                   Box-Jenkins and MATLAB's autocorr: |r| <= 1, r(0) = 1; for white residuals
//                   r(k), k > 0, is about normal with sigma 1/sqrt(N), so +-1.96/sqrt(N) is the
//                   95 % band (drawn in Fig. 14 style plots). Excluded samples leave holes in
//                   the grid: a pair is counted only if both ends are used.
//   correlation time  the first lag with r(k) < 1/e (exponential decay's time constant).
//   histogram       equal-width bins over [min, max] (the maximum in the last bin); default bin
//                   count by the Freedman-Diaconis rule (width 2 IQR / N^(1/3)) clamped to
//                   [5, 100]; the Gaussian of the same mean and sigma in count units,
//                   N width pdf(bin centre).
#ifndef HC_SIM_ANALYZE_HPP
#define HC_SIM_ANALYZE_HPP

#include <cstddef>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/firmware_setup.hpp"
#include "sim/vector_set.hpp"

namespace hc::sim {

// Bad input: the message names the file (and line, column), what is wrong and what to do.
class AnalyzeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One stream of estimates against its reference, used samples only, in time order.
struct Track {
  std::string name;            // "carrier0", "carrier1" (vector set) or "run" (recorded run)
  int carrier = -1;            // vector set carrier, -1 for a recorded run
  double dt_s = 0;             // sample grid step: median interval of the input's time stamps
  std::vector<int64_t> index;  // grid position of each sample (strictly increasing)
  std::vector<double> t_s, x_m, y_m, x_ref_m, y_ref_m;
  size_t samples = 0;   // input samples, used + excluded
  size_t excluded = 0;  // samples left out
  // Why: flag name (vector set: "weak", "unlocked", ..., one count per set bit, so a frame with
  // two bits counts twice) or "valid=0" (recorded run).
  std::map<std::string, size_t> excluded_by;
  size_t used() const { return t_s.size(); }
};

// Names of the firmware's flag bits (firmware/core/frame_pipeline.hpp), "bit6"/"bit7" beyond.
std::string flag_name(unsigned bit);

// Carrier k's track of a vector set: estimate led_xy_um[k] + (c<k>_x_um, c<k>_y_um), truth
// (x_um, y_um) of truth.csv for the same frame, time t_us; frames with c<k>_flags != 0 are
// excluded and counted by flag bit. Throws AnalyzeError if the tables do not line up (row
// count, frame numbers) or lack a column.
Track vector_set_track(const vec::Table& frames, const vec::Table& truth, const FirmwareSetup& fw,
                       int carrier);

// The recorded-run CSV (docs/analyze.md): '#' comment lines and blank lines anywhere; a header
// naming the columns t_s, x_m, y_m (estimate, world), x_ref_m, y_ref_m (reference), optional
// valid (0/1, default 1), in any order, other columns ignored (listed in *ignored). Fields are
// decimal numbers (surrounding spaces allowed); t_s strictly increasing. Throws AnalyzeError
// "origin:line: column 3 'y_m': ..." for a missing or repeated column, a wrong field count, a
// field that is not a number, NaN or infinity, valid other than 0/1, time not increasing, and
// "origin: ..." for fewer than 2 valid rows.
Track parse_recorded_run(const std::string& text, const std::string& origin,
                         std::vector<std::string>* ignored = nullptr);

// Statistics on plain arrays (exposed for the tests; see the definitions above).
double mean(const std::vector<double>& v);                        // NaN when empty
double sample_std(const std::vector<double>& v);                  // N - 1; NaN when N < 2
double rms(const std::vector<double>& v);                         // about zero; NaN when empty
double percentile_nearest_rank(std::vector<double> v, double p);  // p in [0, 100]; NaN if empty
// Median of the differences of consecutive values (a time grid's step); 0 when size < 2.
double median_step(const std::vector<double>& t);

struct Autocorrelation {
  std::vector<double> lag_s;              // k dt, k = 0..K
  std::vector<double> r;                  // empty when the residuals are constant (sum d^2 = 0)
  double band95 = 0;                      // 1.96 / sqrt(N)
  std::optional<size_t> correlation_lag;  // first k with r(k) < 1/e, if within 0..K
  std::optional<double> correlation_time_s;
};
// values[i] at grid position index[i] (strictly increasing); K = min(max_lag, span of index).
Autocorrelation autocorrelation(const std::vector<double>& values,
                                const std::vector<int64_t>& index, size_t max_lag, double dt_s);

struct Histogram {
  double lo = 0, width = 0;  // bin i covers [lo + i width, lo + (i + 1) width)
  std::vector<uint64_t> counts;
  std::vector<double> gaussian;  // N width pdf(centre) of N(mean, sigma); 0 when sigma = 0
  double centre(size_t i) const { return lo + (static_cast<double>(i) + 0.5) * width; }
};
// bins = 0: Freedman-Diaconis (see above). A constant sample (spread below 1e-9 of the values'
// magnitude: double rounding) gets one bin of width 1e-6 (1 um).
Histogram histogram(const std::vector<double>& values, double mean, double sigma, size_t bins = 0);

struct AxisStats {
  double bias = 0, sigma = 0, rms = 0, min = 0, max = 0;
};

struct AnalyzeOptions {
  double max_lag_s = 2.0;     // autocorrelation lags 0..max_lag_s (200 lags at 100 Hz)
  size_t histogram_bins = 0;  // 0 = Freedman-Diaconis
};

struct TrackStats {
  size_t n = 0;
  AxisStats x, y;
  double mean_error = 0, rms_error = 0, median_error = 0, p95_error = 0, max_error = 0;
  std::vector<double> ex, ey, e;  // residuals and Euclidean error per used sample
  Autocorrelation acf_x, acf_y;
  Histogram hist_x, hist_y;
};

// Everything above for one track. Throws AnalyzeError for fewer than 2 samples.
TrackStats analyze_track(const Track& t, const AnalyzeOptions& o = AnalyzeOptions());

struct Analysis {
  std::string kind;         // "vector_set" or "recorded_run"
  std::string source;       // folder or file
  std::string scenario;     // vector set: the manifest's scenario name
  std::string calibration;  // vector set: where the Eq. 1 coefficients came from
  bool recomputed = false;  // frames recomputed with another calibration (--calibration)
  AnalyzeOptions options;
  std::vector<Track> tracks;       // analysed
  std::vector<TrackStats> stats;   // one per track
  std::vector<Track> skipped;      // carriers with fewer than 2 usable frames (counts only)
  std::vector<std::string> notes;  // e.g. ignored columns
};

// A vector set's carriers: `carrier` >= 0 analyses that one (AnalyzeError if it has fewer than
// 2 usable frames, with the exclusion counts), -1 every carrier with at least 2 (AnalyzeError if
// none has). `frames` is frames.csv or its recomputation (same columns).
Analysis analyze_vector_set(const vec::Table& frames, const vec::Table& truth,
                            const FirmwareSetup& fw, int carrier, const AnalyzeOptions& o,
                            const std::string& source);
Analysis analyze_recorded_run(const std::string& text, const std::string& origin,
                              const AnalyzeOptions& o);

// The summary (docs/analyze.md): format, definitions, input, one object per track (counts,
// exclusions, per-axis bias/sigma/rms/min/max, Euclidean mean/rms/median/p95/max in mm,
// autocorrelation with its lags and correlation time, histograms with the Gaussian).
nlohmann::json summary_json(const Analysis& a);

}  // namespace hc::sim

#endif  // HC_SIM_ANALYZE_HPP
