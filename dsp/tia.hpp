// Transimpedance amplifier with its AC coupling: photocurrent (pA) to volts (Q27).
//
//   TIA:          V_tia = Rf / (1 + s Rf Cf) * I        pole 1/(2 pi Rf Cf) = 159 kHz by default
//                 clipped at +-rail_v (daylight DC can saturate the TIA before the coupling)
//   AC coupling:  V_out = s / (s + wc) * V_tia          wc = 2 pi hp_hz (the coupling capacitor
//                 into the band-pass stage's input resistor), output clipped at +-rail_v
//
// Sign: a real TIA (photodiode into the inverting input) gives V = -I Rf. This model uses
// V = +I Rf: every later stage is linear or sign-symmetric up to the band-pass (its rails are
// symmetric) and the lock-in's phase is referenced to the recovered carrier (the PLL locks to
// whatever polarity arrives), so the inversion changes no measured amplitude; it is left out so
// that "more light" reads as "more volts" in vector files.
//
// Discretisation (docs/dsp/afe.md): TIA pole matched (a1 = -e^{-T/(Rf Cf)}) with a 4-tap
// numerator fitted to the analog response from 20 Hz to 45 kHz, exact DC gain; AC coupling
// matched-pole high-pass k (1 - z^-1) / (1 - p z^-1), p = 1 - c, c = 1 - e^{-wc T}, k = 1 - c/2,
// which is exactly 1 at Nyquist and has an exact zero at DC. Both match the analog prototype
// within 0.005 dB / 0.04 deg (together) at 100 Hz, 5, 11, 17 and 40 kHz.
//
// Arithmetic contract
// -------------------
// * Input: int32_t picoamperes. Output: int32_t Q27 volts, clamped to +-round(rail_v * 2^27).
// * TIA stage: hc::Biquad (dsp/biquad.hpp) with a2 = 0, coefficients in Q27-LSB per pA with S
//   fractional bits (S = 26 for Rf = 100 kOhm: the gain 13.4 LSB/pA needs the headroom), int64
//   accumulator, one rounding half up, output clamped to the rails and stored clamped.
// * Coupling stage, written as y = k v - u with u[n] = u[n-1] + c (k v[n-1] - u[n-1]) (u is the
//   coupling capacitor's charge): k v and u are int64_t Q51 volts (24 fractional bits below the
//   Q27 LSB, so a 1 LSB input step still moves the state; the leak c is 0.0047 at 300 Hz).
//   c: int32_t with N fractional bits, the largest N with c 2^N < 2^31 (N = 38 at 300 Hz; N >= 33
//   for hp_hz <= 10 kHz). c (k v - u) is an exact 64x32-bit product split in two 32-bit halves
//   (mul64x32_shr_round), rounded half up to Q51. k v = v 2^24 - round(c v / 2^(N+1-24)).
//   The output is rounded half up from Q51 to Q27 and clamped to the rails.
#ifndef HC_DSP_TIA_HPP
#define HC_DSP_TIA_HPP

#include <stdint.h>

#include "dsp/biquad.hpp"
#include "dsp/digest.hpp"
#include "dsp/fixed.hpp"

namespace hc {

struct TiaParams {
  double rf_ohm = 100e3;     // feedback resistor; in (0, 100 MOhm]
  double cf_farad = 10e-12;  // feedback capacitor (pole 1/(2 pi Rf Cf) = 159 kHz); > 0
  double hp_hz = 300.0;      // AC-coupling corner; in (0, 10 kHz]
  double rail_v = 2.4;       // TIA and coupled-node swing around mid-supply; in (0, 16)
};

struct TiaCoeffs {
  BiquadCoeffs tia;       // TIA gain and pole (input pA, output Q27 V)
  int32_t hp_c = 0;       // coupling leak c, Q(hp_shift)
  unsigned hp_shift = 0;  // N
  int32_t rail = 0;       // Q27
};

class Tia {
 public:
  static const unsigned kStateFracBits = 24;  // coupling state Q(27 + 24) = Q51

  // Throws std::invalid_argument naming the parameter ("tia.rf_ohm must be ...").
  explicit Tia(const TiaParams& p);

  void reset() {
    lp_.reset();
    u_ = 0;
    kv1_ = 0;
  }

  int32_t process(int32_t i_pa) {
    const int32_t v = lp_.process(i_pa);  // TIA output, at its rails
    u_ += fx::mul64x32_shr_round(kv1_ - u_, c_.hp_c, c_.hp_shift);
    kv1_ = static_cast<int64_t>(v) * (int64_t{1} << kStateFracBits) -
           fx::shr_round(fx::mul32x32(c_.hp_c, v), c_.hp_shift + 1 - kStateFracBits);
    const int64_t y = fx::shr_round(kv1_ - u_, kStateFracBits);
    return static_cast<int32_t>(fx::clamp64(y, -c_.rail, c_.rail));
  }

  void digest(Digest& d) const {
    lp_.digest(d);
    d.i64(u_);
    d.i64(kv1_);
  }

  const TiaCoeffs& coeffs() const { return c_; }
  const TiaParams& params() const { return p_; }

 private:
  TiaParams p_;
  TiaCoeffs c_;
  Biquad lp_;
  int64_t u_ = 0;    // coupling capacitor charge, Q51
  int64_t kv1_ = 0;  // k v[n-1], Q51
};

namespace afe_design {
// Validates p and returns the double design: TIA numerator b (4 taps, V per pA), poles a =
// {1, a1}, and the coupling leak c. Shared by Tia and TiaRef.
void tia_design(const TiaParams& p, std::vector<double>& b, std::vector<double>& a, double& c);
// Analog prototypes, V/A: the TIA alone, the coupling alone (V/V), and both.
cplx tia_lp_analog(const TiaParams& p, double f_hz);
cplx tia_hp_analog(const TiaParams& p, double f_hz);
inline cplx tia_analog(const TiaParams& p, double f_hz) {
  return tia_lp_analog(p, f_hz) * tia_hp_analog(p, f_hz);
}
// Response of the quantised integer design, V/A (from coeffs()).
cplx tia_response(const TiaCoeffs& c, double f_hz);
cplx tia_hp_response(const TiaCoeffs& c, double f_hz);
}  // namespace afe_design

}  // namespace hc

#endif  // HC_DSP_TIA_HPP
