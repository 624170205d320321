// Carrier-recovery PLL: a CD4046-class loop (hard-limited input, XOR phase detector PC1, active
// PI loop filter with one ripple pole, VCO as a 32-bit NCO, PC1-based lock detector), one per LED
// carrier, fed by the sum of the three band-passed photodiode signals (docs/dsp/pll.md).
//
// Arithmetic contract (per sample, `Pll::process`)
// ------------------------------------------------
// * Input: int32 Q4.27 volts. Limiter: s = +1 if x > h, -1 if x < -h, else the previous s
//   (h = hysteresis in Q27, default 0). Only the sign reaches the loop, so the loop gain does not
//   depend on the signal amplitude (as the 4046's self-biased input comparator).
// * Phase detector (XOR, 4046 PC1): the product of the limited input and square_q(phase),
//   averaged over the sample interval (n-1, n] as the analog XOR output seen by the loop filter:
//   the comparator edge is placed by linear interpolation of the input to its threshold,
//   alpha = round(2^15 (h - x[n-1]) / (x[n] - x[n-1])) on a rising switch, mirrored on a falling
//   one (int64, numerator < 2^48, both operands >= 0, so '/' rounds as written), the square_q edge
//   by beta = round(2^15 d / w), d = distance of phase(n-1) to the edge (< 2^31, at most one edge
//   since w < 2^31). pd = sum of segment products x lengths, Q15 in
//   [-2^15, 2^15]. Its average is (2/pi) * phase error for |error| <= pi/2 (triangular), zero
//   when the input is aligned with square_i(phase); the edge interpolation keeps the sample grid
//   (0.27 rad per sample at 17 kHz) from quantising the lock point.
// * Loop filter, all states int64, frequency in NCO words scaled by 2^16 ("Q16 words"):
//     integrator  I += round(ki * pd / 2^15)   ki  : int64, Q16 words per sample, < 2^37
//                 I  = clamp(I, -dw*2^16, +dw*2^16)        (anti-windup: NCO stays in range)
//     PI output   v  = 2 * kp * pd + I         kp  : int64, words (Q0), < 2^29 (exact)
//     ripple pole y += round((v - y) * a / 2^30)   a : int32 Q1.30, the 95-bit product is formed
//                 exactly as (hi * a + round(lo * a / 2^30)) with v - y = hi * 2^30 + lo
//     NCO word    w  = clamp(w0 + round(y / 2^16), w0 - dw, w0 + dw)   (uint32; w0 + dw < 2^31 is
//                 checked at construction)
// * NCO: phase (uint32, full turn 2^32) += w after the sample's outputs are formed, so the
// reference
//   for sample n is computed before sample n is consumed (causal, as the hardware).
// * Lock detector: m (int64 holding Q2.30) += round((ld * 2^30 - m) * b / 2^30), ld = s *
//   square_i(phase) in {-1, +1}, b int32 Q1.30; |m| <= 2^30, product < 2^61. Flag asserts when
//   m > assert (Q30) and deasserts when m < deassert (Q30).
// * Rounding: shr_round (half up) everywhere; no saturation is needed because every state is
//   bounded by the clamps above (|I| < 2^46, |y| < 2^47).
#ifndef HC_DSP_PLL_HPP
#define HC_DSP_PLL_HPP

#include <stdint.h>

#include "dsp/digest.hpp"
#include "dsp/fixed.hpp"
#include "dsp/nco.hpp"
#include "dsp/units.hpp"

namespace hc {

struct PllParams {
  // Nominal LED carrier (Hz); the NCO's centre frequency. Defaults of the setups: 5, 11, 17 kHz.
  double carrier_hz = 11000.0;
  // Natural frequency (Hz) and damping of the type-2 loop. 100 Hz / 0.707 locks from a +-1 %
  // LED offset within a predicted 19.2 ms at 17 kHz (measured: worst 12.9 ms over all initial
  // phases, typical 6.5 ms; docs/dsp/pll.md) and keeps the 2f phase ripple at or below 2 mrad rms.
  double fn_hz = 100.0;
  double zeta = 0.707;
  // Tuning range: the NCO is limited to carrier * (1 +- tuning_range), as the 4046 VCO's
  // fmin/fmax (R1, R2, C1). This is the hold-in (lock) range.
  double tuning_range = 0.05;
  // Ripple pole of the loop filter (Hz): attenuates the XOR output's 2f square (10..34 kHz) by
  // 10..34x while costing 9 degrees of phase margin (65.5 -> 56.6) at the 154 Hz crossover.
  double ripple_pole_hz = 1000.0;
  // Lock detector: first-order low-pass time constant (s) and hysteresis thresholds on its
  // output (1 = input always in phase with square_i, 0 = uncorrelated).
  double lock_tau_s = 0.003;
  double lock_assert = 0.6;
  double lock_deassert = 0.3;
  // Input comparator hysteresis (V), 0 = plain sign.
  double hysteresis_v = 0.0;
};

// The loop's design quantities (continuous-time equivalent), computed from PllParams; the
// constructor of Pll and PllRef validates the parameters through it.
struct PllDesign {
  double fs_hz;
  double wn;           // natural frequency, rad/s
  double zeta;         // damping
  double kd;           // phase detector gain, PD units per rad (2/pi, output +-1)
  double kp_rad_s;     // proportional gain: NCO rad/s per PD unit (= 2 zeta wn / kd)
  double ki_rad_s2;    // integral gain: NCO rad/s^2 per PD unit (= wn^2 / kd)
  double ripple_a;     // ripple pole: 1 - exp(-2 pi fp / fs)
  double lock_b;       // lock filter: 1 - exp(-1 / (tau fs))
  double hold_in_hz;   // lock range: +- carrier * tuning_range
  double lock_in_hz;   // single-beat lock-in range ~ (pi/2) 2 zeta wn / (2 pi) (triangular PD)
  double noise_bw_hz;  // one-sided loop noise bandwidth B_L = wn (zeta + 1/(4 zeta)) / 2

  // Predicted time (s) from reset to the lock flag for an input offset of offset_hz: Gardner's
  // pull-in time dw^2 / (2 zeta wn^3), plus settling 4 / (zeta wn), plus the lock filter's rise
  // from 0 to the assert threshold, tau ln(1 / (1 - assert)), plus the hang-up near the unstable
  // point (initial phase error ~ pi): escape from hangup_rad to pi/2 at the rate of the loop
  // linearised there, lambda = wn (zeta + sqrt(zeta^2 + 1)): ln(pi / (2 hangup_rad)) / lambda.
  // A uniformly random initial phase starts within 0.01 rad of the unstable trajectory with
  // probability 0.3 %. A bound (the settling term is to 2 %), not an estimate.
  double predicted_lock_time_s(double offset_hz, double hangup_rad = 0.01) const;
  // Predicted time (s) for the lock flag to drop once the input is removed: the lock filter's
  // decay from 1 to the deassert threshold, tau ln(1 / deassert).
  double predicted_unlock_time_s() const;

  double lock_tau_s;
  double lock_assert;
  double lock_deassert;
};

// Validates p (throws std::invalid_argument naming the parameter) and derives the design.
PllDesign pll_design(const PllParams& p);

struct PllCoeffs {
  uint32_t w0;       // centre frequency word
  uint32_t dw;       // tuning range in words (+-)
  int64_t kp;        // proportional gain, words per PD unit (Q0), < 2^29
  int64_t ki;        // integral gain, Q16 words per PD unit per sample, < 2^37
  int32_t ripple_a;  // Q1.30
  int32_t lock_b;    // Q1.30
  int32_t assert_q30;
  int32_t deassert_q30;
  int32_t hysteresis_q27;
};

struct PllOut {
  int32_t ref_i;        // +-1: square_i(phase), aligned with the input when locked (mixer ref)
  int32_t ref_q;        // +-1: square_q(phase), the phase detector's reference
  int16_t ref_sin_q15;  // sin(phase), Q15, for a multiplier-type mixer
  uint32_t phase;       // NCO phase of this sample (full turn 2^32)
  uint32_t freq_word;   // NCO word applied after this sample (f = w fs / 2^32)
  bool locked;          // lock flag after this sample
  int32_t lock_metric;  // lock filter output after this sample, Q2.30 (1.0 = 2^30)
  int32_t pd;           // XOR output averaged over (n-1, n], Q15 (+-32768 = +-1)
};

class Pll {
 public:
  explicit Pll(const PllParams& p = PllParams());

  void reset() {
    phase_ = 0;
    prev_phase_ = 0;
    prev_x_ = 0;
    limiter_ = 1;
    integ_ = 0;
    ripple_ = 0;
    lock_m_ = 0;
    locked_ = false;
  }

  PllOut process(int32_t x_q27) {
    PllOut o;
    o.phase = phase_;
    o.ref_i = nco::square_i(phase_);
    o.ref_q = nco::square_q(phase_);
    o.ref_sin_q15 = nco::sin_q15(phase_);

    // Comparator, and where in the interval (n-1, n] its output switched (Q15 of the interval,
    // linear interpolation of the input to the threshold it crossed; 2^15 = no switch).
    const int32_t s0 = limiter_;
    int64_t alpha = kOne;
    if (s0 < 0 && x_q27 > c_.hysteresis_q27) {
      limiter_ = 1;
      alpha = frac_q15(static_cast<int64_t>(c_.hysteresis_q27) - prev_x_,
                       static_cast<int64_t>(x_q27) - prev_x_);
    } else if (s0 > 0 && x_q27 < -c_.hysteresis_q27) {
      limiter_ = -1;
      alpha = frac_q15(prev_x_ + c_.hysteresis_q27, prev_x_ - static_cast<int64_t>(x_q27));
    }
    prev_x_ = x_q27;
    // Where the quadrature square switched between phase(n-1) and phase(n): at most one edge,
    // since the word is below 2^31 (NCO below fs/2).
    const int32_t q0 = nco::square_q(prev_phase_);
    int64_t beta = kOne;
    if (q0 != o.ref_q) {
      const uint32_t u = prev_phase_ + 0x40000000u;  // square_q(p) = +1 iff u < 2^31
      const int64_t dist = q0 > 0 ? int64_t{0x80000000} - u : int64_t{0x100000000} - u;
      beta = frac_q15(dist, static_cast<int64_t>(phase_ - prev_phase_));
    }
    prev_phase_ = phase_;
    // XOR output averaged over the interval, Q15: segments [0, first), [first, last), [last, 1).
    const int64_t first = alpha < beta ? alpha : beta;
    const int64_t last = alpha < beta ? beta : alpha;
    const int32_t mid = alpha < beta ? limiter_ * q0 : s0 * o.ref_q;
    const int64_t pd = s0 * q0 * first + mid * (last - first) + limiter_ * o.ref_q * (kOne - last);
    o.pd = static_cast<int32_t>(pd);

    integ_ = fx::clamp64(integ_ + fx::shr_round(c_.ki * pd, 15), -integ_max_, integ_max_);
    const int64_t v = 2 * c_.kp * pd + integ_;  // kp words x pd Q15 -> Q16 words
    ripple_ += mul_q30_exact(v - ripple_, c_.ripple_a);
    const int64_t w =
        fx::clamp64(static_cast<int64_t>(c_.w0) + fx::shr_round(ripple_, 16), wmin_, wmax_);
    o.freq_word = static_cast<uint32_t>(w);
    phase_ += o.freq_word;

    const int64_t target = static_cast<int64_t>(limiter_ * o.ref_i) * (int64_t{1} << 30);
    lock_m_ += fx::shr_round((target - lock_m_) * c_.lock_b, 30);
    if (locked_) {
      if (lock_m_ < c_.deassert_q30) locked_ = false;
    } else if (lock_m_ > c_.assert_q30) {
      locked_ = true;
    }
    o.locked = locked_;
    o.lock_metric = static_cast<int32_t>(lock_m_);
    return o;
  }

  void digest(Digest& d) const {
    d.u32(phase_);
    d.u32(prev_phase_);
    d.i32(prev_x_);
    d.i32(limiter_);
    d.i64(integ_);
    d.i64(ripple_);
    d.i64(lock_m_);
    d.byte(locked_ ? 1 : 0);
  }

  const PllCoeffs& coeffs() const { return c_; }
  const PllDesign& design() const { return design_; }
  const PllParams& params() const { return p_; }

  // round(d * a / 2^30) for any |d| < 2^62 and 0 <= a < 2^31, exactly: d = hi * 2^30 + lo with
  // 0 <= lo < 2^30, so d * a / 2^30 = hi * a + lo * a / 2^30 and only the last term is rounded.
  static int64_t mul_q30_exact(int64_t d, int32_t a) {
    const int64_t hi = fx::shr_floor(d, 30);
    const int64_t lo = d - hi * (int64_t{1} << 30);
    return hi * a + fx::shr_round(lo * a, 30);
  }

 private:
  static constexpr int64_t kOne = 32768;  // a whole sample interval, Q15
  // round(num * 2^15 / den) for 0 <= num <= den, den > 0, both < 2^33: in [0, 2^15].
  static int64_t frac_q15(int64_t num, int64_t den) { return (num * kOne + den / 2) / den; }

  PllParams p_;
  PllDesign design_;
  PllCoeffs c_;
  int64_t kp_q16_;
  int64_t integ_max_;
  int64_t wmin_;
  int64_t wmax_;

  uint32_t phase_;
  uint32_t prev_phase_;
  int32_t prev_x_;
  int32_t limiter_;
  int64_t integ_;
  int64_t ripple_;
  int64_t lock_m_;
  bool locked_;
};

}  // namespace hc

#endif  // HC_DSP_PLL_HPP
