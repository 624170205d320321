// Reference twin of the lock-in demodulator (dsp/lockin.hpp) in double, from the same
// LockinParams: the same mixer, the bilinear-transformed Butterworth state-variable low-pass with
// unquantised coefficients, gain and rails. Also the analog prototype's response.
#ifndef HC_DSP_LOCKIN_REF_HPP
#define HC_DSP_LOCKIN_REF_HPP

#include <complex>
#include <cstdint>

#include "dsp/lockin.hpp"

namespace hc {

class LockinRef {
 public:
  // Same validation (and messages) as Lockin.
  explicit LockinRef(const LockinParams& p = LockinParams());

  void reset() {
    s1_ = 0;
    s2_ = 0;
    prev_sin_ = 0;
  }

  // v in volts; the reference as in Lockin::process (ref_sin_q15 / 32767 for the multiplier;
  // the Square mixer's crossing sample uses r = 2 s / |d| unrounded).
  double process(double v, int32_t ref_square, int16_t ref_sin_q15);

  const LockinParams& params() const { return p_; }

  // The analog prototype (2nd-order Butterworth low-pass, unity DC gain) at f_hz with cut-off fc:
  // H(s) = w0^2 / (s^2 + (w0 / Q) s + w0^2), s = j 2 pi f.
  static std::complex<double> prototype(double f_hz, double fc_hz);

 private:
  LockinParams p_;
  double b1_, a2_, a3_;
  double s1_ = 0, s2_ = 0;
  int prev_sin_ = 0;
};

}  // namespace hc

#endif  // HC_DSP_LOCKIN_REF_HPP
