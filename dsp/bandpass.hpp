// Carrier band-pass: the 2nd-order active band-pass that follows the TIA, one per carrier.
//
//   H(s) = G (w0/Q) s / (s^2 + (w0/Q) s + w0^2),   centre gain G at f0, rails +-rail_v.
//
// Discretisation (docs/dsp/afe.md): poles matched (impulse invariance of the pole pair),
//   a1 = -2 e^{-zeta w0 T} cos(w0 T sqrt(1 - zeta^2)),  a2 = e^{-2 zeta w0 T},  zeta = 1/(2Q),
// and a 4-tap numerator b0..b3 fitted (least squares on the relative complex error, 20 Hz to
// 45 kHz) with an exact zero at DC. It matches the analog magnitude and phase within 0.01 dB and
// 0.2 deg at 100 Hz, 5, 11, 17 and 40 kHz (the bilinear transform misses by 0.3-0.4 dB at 40 kHz).
//
// Arithmetic contract (see dsp/biquad.hpp for the section itself)
// -------------------
// * Input and output: int32_t Q27 volts. Coefficients: int32_t Q2.29 for the defaults (the shift
//   drops below 29 only if gain is so large that sum|coefficients| would exceed 2^31).
// * Accumulator int64_t, exact; one rounding (half up, first-order error feedback) at the output;
//   output clamped to +-round(rail_v * 2^27) and stored clamped (the op-amp saturates).
#ifndef HC_DSP_BANDPASS_HPP
#define HC_DSP_BANDPASS_HPP

#include <stdint.h>

#include "dsp/biquad.hpp"
#include "dsp/digest.hpp"

namespace hc {

struct BandpassParams {
  double f0_hz = 11000.0;  // centre frequency: the carrier (5, 11 or 17 kHz); 0 < f0 < fs/2
  double q = 5.0;          // quality factor (docs/dsp.md default design); > 0.5
  double gain = 10.0;      // centre gain (V/V); > 0
  double rail_v = 2.4;     // output saturates at +-rail_v around mid-supply; > 0, < 16
};

class Bandpass {
 public:
  // Throws std::invalid_argument naming the parameter ("bandpass.q must be > 0.5, got 0").
  explicit Bandpass(const BandpassParams& p);

  void reset() { bq_.reset(); }
  int32_t process(int32_t v_q27) { return bq_.process(v_q27); }
  void digest(Digest& d) const { bq_.digest(d); }

  const BiquadCoeffs& coeffs() const { return bq_.coeffs(); }
  const BandpassParams& params() const { return p_; }

 private:
  BandpassParams p_;
  Biquad bq_;
};

namespace afe_design {
// Validates p (throws naming the parameter) and returns the double design: b (4 taps) and
// a = {1, a1, a2}, in V/V. Shared by Bandpass and BandpassRef.
void bandpass_design(const BandpassParams& p, std::vector<double>& b, std::vector<double>& a);
// The analog prototype H(j 2 pi f).
cplx bandpass_analog(const BandpassParams& p, double f_hz);
}  // namespace afe_design

}  // namespace hc

#endif  // HC_DSP_BANDPASS_HPP
