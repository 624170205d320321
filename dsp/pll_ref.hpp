// Double-precision twin of Pll (dsp/pll.hpp): the same limiter, XOR detector, PI filter with
// ripple pole and anti-windup clamp, NCO (phase in turns, double) and lock detector, built from the
// same PllParams with the unquantised design values. Used to bound the bit-exact loop's phase
// trajectory (tests/dsp/pll_test.cpp, PllTest.TwinAgreesWithBitExactLoop).
#ifndef HC_DSP_PLL_REF_HPP
#define HC_DSP_PLL_REF_HPP

#include "dsp/pll.hpp"

namespace hc {

struct PllRefOut {
  double ref_i;        // +-1
  double ref_q;        // +-1
  double ref_sin;      // sin(2 pi phase)
  double phase;        // NCO phase of this sample, turns in [0, 1)
  double freq_hz;      // NCO frequency applied after this sample
  bool locked;         // lock flag after this sample
  double lock_metric;  // lock filter output after this sample (1 = in phase)
  double pd;           // XOR output averaged over the sample interval, in [-1, 1]
};

class PllRef {
 public:
  explicit PllRef(const PllParams& p = PllParams());
  void reset();
  // x in volts.
  PllRefOut process(double x);
  const PllDesign& design() const { return d_; }

 private:
  PllParams p_;
  PllDesign d_;
  double f0_;     // centre, turns per sample
  double df_;     // tuning range, turns per sample
  double kp_;     // turns per sample per PD unit
  double ki_;     // turns per sample per PD unit per sample
  double phase_;  // turns in [0, 1)
  double prev_phase_;
  double prev_x_;
  double limiter_;
  double integ_;
  double ripple_;
  double lock_m_;
  bool locked_;
};

}  // namespace hc

#endif  // HC_DSP_PLL_REF_HPP
