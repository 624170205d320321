#include "dsp/pll_ref.hpp"

#include <algorithm>
#include <cmath>

namespace hc {

PllRef::PllRef(const PllParams& p) : p_(p), d_(pll_design(p)) {
  const double fs = d_.fs_hz;
  f0_ = p.carrier_hz / fs;
  df_ = f0_ * p.tuning_range;
  kp_ = d_.kp_rad_s / (2.0 * M_PI * fs);
  ki_ = d_.ki_rad_s2 / fs / (2.0 * M_PI * fs);
  reset();
}

void PllRef::reset() {
  phase_ = 0.0;
  prev_phase_ = 0.0;
  prev_x_ = 0.0;
  limiter_ = 1.0;
  integ_ = 0.0;
  ripple_ = 0.0;
  lock_m_ = 0.0;
  locked_ = false;
}

PllRefOut PllRef::process(double x) {
  PllRefOut o;
  o.phase = phase_;
  o.ref_i = phase_ < 0.5 ? 1.0 : -1.0;
  const double pq = phase_ + 0.25 >= 1.0 ? phase_ - 0.75 : phase_ + 0.25;
  o.ref_q = pq < 0.5 ? 1.0 : -1.0;
  o.ref_sin = std::sin(2.0 * M_PI * phase_);

  const double s0 = limiter_;
  double alpha = 1.0;  // where in (n-1, n] the comparator switched (1 = no switch)
  if (s0 < 0 && x > p_.hysteresis_v) {
    limiter_ = 1.0;
    alpha = (p_.hysteresis_v - prev_x_) / (x - prev_x_);
  } else if (s0 > 0 && x < -p_.hysteresis_v) {
    limiter_ = -1.0;
    alpha = (prev_x_ + p_.hysteresis_v) / (prev_x_ - x);
  }
  prev_x_ = x;
  const double uq = prev_phase_ + 0.25 >= 1.0 ? prev_phase_ - 0.75 : prev_phase_ + 0.25;
  const double q0 = uq < 0.5 ? 1.0 : -1.0;
  double beta = 1.0;  // where the quadrature square switched
  if (q0 != o.ref_q) {
    const double step = phase_ >= prev_phase_ ? phase_ - prev_phase_ : phase_ + 1.0 - prev_phase_;
    beta = ((q0 > 0 ? 0.5 : 1.0) - uq) / step;
  }
  prev_phase_ = phase_;
  const double first = std::min(alpha, beta);
  const double last = std::max(alpha, beta);
  const double mid = alpha < beta ? limiter_ * q0 : s0 * o.ref_q;
  o.pd = s0 * q0 * first + mid * (last - first) + limiter_ * o.ref_q * (1.0 - last);
  integ_ = std::clamp(integ_ + ki_ * o.pd, -df_, df_);
  const double v = kp_ * o.pd + integ_;
  ripple_ += (v - ripple_) * d_.ripple_a;
  const double f = std::clamp(f0_ + ripple_, f0_ - df_, f0_ + df_);
  o.freq_hz = f * d_.fs_hz;
  phase_ += f;
  phase_ -= std::floor(phase_);

  lock_m_ += (limiter_ * o.ref_i - lock_m_) * d_.lock_b;
  if (locked_) {
    if (lock_m_ < p_.lock_deassert) locked_ = false;
  } else if (lock_m_ > p_.lock_assert) {
    locked_ = true;
  }
  o.locked = locked_;
  o.lock_metric = lock_m_;
  return o;
}

}  // namespace hc
