// The accuracy budget of a scenario (docs/accuracy.md): the position error's standard deviation
// per axis contributed by each error source alone, their root-sum-square, and the full
// simulation beside it.
//
// Method. Every term is the sample standard deviation (N - 1) over the frames of a paired
// difference: two estimates of the same frames that differ only in that source, so the
// trajectory, the seeds and every other source cancel exactly.
//   ideal run          the scenario with every disturbance off: photodiode noise off, ambient
//                      light dark, ADC noise 0, no vibration, the other carrier's LED unlit.
//   calibration model  Eq. 1 (the set's calibration, in double) on the exact noise-free
//                      photocurrent ratios at the frame's centre, minus the truth.
//   exact inversion    (for comparison, not in the RSS) the exact inversion of difference over
//                      sum for cosine sensitivity (est::direction_from_ratios) in place of Eq. 1,
//                      on the same exact photocurrents: how much of the model error is the
//                      quadratic's, and how much the sensitivity's departure from a cosine.
//   demodulator        Eq. 1 on the ratios of the ideal run's lock-in voltages (lockin.csv,
//                      before the ADC), minus the same on the exact photocurrents: the lock-in's
//                      low-pass lag and ripple, the AC coupling, finite settling.
//   ADC quantization   the firmware core on the ideal run's codes, minus Eq. 1 on the same
//                      frame's lock-in voltages (the same samples, unquantized).
//   shot noise         ideal + the scenario's ambient light + shot noise only (Johnson noise and
//                      the amplifier floor off), minus ideal + ambient without noise.
//   TIA noise          the same with all photodiode noise on; the TIA's share is the quadrature
//                      difference sqrt(sigma_all^2 - sigma_shot^2) (the synthesis draws shot and
//                      amplifier noise in one sum, so the two cannot be switched apart).
//   ADC noise          ideal + chain.adc.noise_lsb of the scenario, minus ideal.
//   ambient light      ideal + the scenario's ambient (DC, flicker, ballast, PWM), noise off,
//                      minus ideal: what the band-pass and lock-in leave of the disturber.
//   carrier crosstalk  ideal with the other carrier's LED lit as in the scenario, minus ideal.
//   sensor tilt        ideal + the scenario's vibration (roll, pitch), minus ideal.
//   height error       the full run's codes through the firmware core with Z + height_error,
//                      minus with Z (Eq. 1 scales with Z: the error is the offset times dZ/Z).
//   PLL phase jitter   not a separate run: the PLL is driven by the same noisy photocurrents,
//                      so its jitter is inside the noise terms; the three lock-ins of a carrier
//                      share its reference and identical filters, so a phase error scales the
//                      three amplitudes alike and cancels in the ratios to first order.
//   full simulation    the scenario as written, the firmware core's positions minus the truth.
// Frames flagged by the firmware in either run of a pair are left out of that pair.
#ifndef HC_SIM_BUDGET_HPP
#define HC_SIM_BUDGET_HPP

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sim/generate.hpp"

namespace hc::sim {

struct BudgetOptions {
  int carrier = 0;
  double height_error_m = 0.01;        // the error of the a-priori height Z
  std::vector<std::string> overrides;  // applied to the scenario first (--set)
  std::string work_dir;  // scratch folder for the runs (default: a temporary folder, removed)
};

struct BudgetTerm {
  std::string source;
  std::string method;  // how it was isolated
  double sigma_x_m = 0, sigma_y_m = 0;
  size_t frames = 0;
  bool in_rss = true;  // false for the full simulation line and for PLL jitter (inside noise)
};

struct BudgetReport {
  std::string scenario;
  std::string calibration;
  double z_m = 0;
  int carrier = 0;
  std::vector<BudgetTerm> terms;  // the sources, then "root-sum-square", then "full simulation"
  const BudgetTerm& term(const std::string& source) const;
};

// Runs the budget of the scenario file `path`. Throws ScenarioError / std::runtime_error.
BudgetReport error_budget(const std::string& path, const BudgetOptions& o,
                          const Progress& progress = Progress());

nlohmann::json budget_json(const BudgetReport& r);

}  // namespace hc::sim

#endif  // HC_SIM_BUDGET_HPP
