#include "dsp/pll.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace hc {

namespace {

[[noreturn]] void bad(const char* name, const std::string& rule, double got) {
  std::ostringstream s;
  s << "pll." << name << " must be " << rule << ", got " << got;
  throw std::invalid_argument(s.str());
}

int32_t round_i32(double v) {
  return static_cast<int32_t>(std::llround(v));
}

}  // namespace

PllDesign pll_design(const PllParams& p) {
  const double fs = static_cast<double>(kFs);
  if (!(p.carrier_hz > 0.0 && p.carrier_hz < fs / 2))
    bad("carrier_hz", "in (0, fs/2)", p.carrier_hz);
  // One NCO step must stay below half a turn (at most one square edge per sample interval).
  if (!(p.carrier_hz * (1.0 + std::fabs(p.tuning_range)) < fs / 2)) {
    bad("carrier_hz", "below fs / (2 (1 + tuning_range))", p.carrier_hz);
  }
  // The loop must be slow against the carrier (the XOR detector only averages to the phase error
  // over a carrier period) and against fs (the discrete integrators approximate the analog loop).
  const double fn_max = std::fmin(p.carrier_hz / 10.0, fs / 200.0);
  if (!(p.fn_hz >= 1.0 && p.fn_hz <= fn_max)) {
    bad("fn_hz", "in [1, min(carrier/10, fs/200) = " + std::to_string(fn_max) + "]", p.fn_hz);
  }
  if (!(p.zeta > 0.0 && p.zeta <= 4.0)) bad("zeta", "in (0, 4]", p.zeta);
  if (!(p.tuning_range > 0.0 && p.tuning_range < 0.5)) {
    bad("tuning_range", "in (0, 0.5)", p.tuning_range);
  }
  // Below 4 fn the ripple pole eats the phase margin; above fs/10 it no longer filters.
  if (!(p.ripple_pole_hz >= 4.0 * p.fn_hz && p.ripple_pole_hz <= fs / 10.0)) {
    bad("ripple_pole_hz", "in [4 fn, fs/10]", p.ripple_pole_hz);
  }
  if (!(p.lock_tau_s >= 10.0 / fs && p.lock_tau_s <= 1.0)) {
    bad("lock_tau_s", "in [10/fs, 1]", p.lock_tau_s);
  }
  if (!(p.lock_assert > 0.0 && p.lock_assert < 1.0)) bad("lock_assert", "in (0, 1)", p.lock_assert);
  if (!(p.lock_deassert > 0.0 && p.lock_deassert < p.lock_assert)) {
    bad("lock_deassert", "in (0, lock_assert)", p.lock_deassert);
  }
  if (!(p.hysteresis_v >= 0.0 && p.hysteresis_v < 15.0)) {
    bad("hysteresis_v", "in [0, 15)", p.hysteresis_v);
  }

  PllDesign d{};
  d.fs_hz = fs;
  d.wn = 2.0 * M_PI * p.fn_hz;
  d.zeta = p.zeta;
  d.kd = 2.0 / M_PI;
  d.kp_rad_s = 2.0 * p.zeta * d.wn / d.kd;
  d.ki_rad_s2 = d.wn * d.wn / d.kd;
  d.ripple_a = 1.0 - std::exp(-2.0 * M_PI * p.ripple_pole_hz / fs);
  d.lock_b = 1.0 - std::exp(-1.0 / (p.lock_tau_s * fs));
  d.hold_in_hz = p.carrier_hz * p.tuning_range;
  d.lock_in_hz = M_PI * p.zeta * d.wn / (2.0 * M_PI);
  d.noise_bw_hz = d.wn * (p.zeta + 1.0 / (4.0 * p.zeta)) / 2.0;
  d.lock_tau_s = p.lock_tau_s;
  d.lock_assert = p.lock_assert;
  d.lock_deassert = p.lock_deassert;
  return d;
}

double PllDesign::predicted_lock_time_s(double offset_hz, double hangup_rad) const {
  const double dw = 2.0 * M_PI * offset_hz;
  const double pull_in = dw * dw / (2.0 * zeta * wn * wn * wn);
  const double settle = 4.0 / (zeta * wn);
  const double detect = lock_tau_s * std::log(1.0 / (1.0 - lock_assert));
  const double lambda = wn * (zeta + std::sqrt(zeta * zeta + 1.0));
  const double hangup = hangup_rad < M_PI / 2 ? std::log(M_PI / 2 / hangup_rad) / lambda : 0.0;
  return pull_in + settle + detect + hangup;
}

double PllDesign::predicted_unlock_time_s() const {
  return lock_tau_s * std::log(1.0 / lock_deassert);
}

Pll::Pll(const PllParams& p) : p_(p), design_(pll_design(p)) {
  const double fs = design_.fs_hz;
  // rad/s -> NCO words: w = omega * 2^32 / (2 pi fs).
  const double words_per_rad_s = 4294967296.0 / (2.0 * M_PI * fs);
  c_.w0 = nco::freq_word(static_cast<uint64_t>(std::llround(p.carrier_hz * 1000.0)), kFs);
  c_.dw = static_cast<uint32_t>(std::llround(static_cast<double>(c_.w0) * p.tuning_range));
  c_.kp = std::llround(design_.kp_rad_s * words_per_rad_s);
  c_.ki = std::llround(design_.ki_rad_s2 / fs * words_per_rad_s * 65536.0);
  c_.ripple_a = round_i32(design_.ripple_a * 1073741824.0);
  c_.lock_b = round_i32(design_.lock_b * 1073741824.0);
  c_.assert_q30 = round_i32(p.lock_assert * 1073741824.0);
  c_.deassert_q30 = round_i32(p.lock_deassert * 1073741824.0);
  c_.hysteresis_q27 = q27_from_volts(p.hysteresis_v);
  kp_q16_ = c_.kp * 65536;
  integ_max_ = static_cast<int64_t>(c_.dw) * 65536;
  wmin_ = static_cast<int64_t>(c_.w0) - c_.dw;
  wmax_ = static_cast<int64_t>(c_.w0) + c_.dw;
  reset();
}

}  // namespace hc
