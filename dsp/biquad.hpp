// Shared integer IIR section of the analog front end: two poles, up to four numerator taps.
//
//   y[n] = sat( round( (b0 x[n] + b1 x[n-1] + b2 x[n-2] + b3 x[n-3]
//                       - a1 y[n-1] - a2 y[n-2]) / 2^S ) )
//
// A plain biquad is the case b3 = 0. The fourth tap is what lets a matched-pole design follow the
// analog prototype's magnitude *and* phase up to 40 kHz at fs = 400 kHz (docs/dsp/afe.md): with
// three taps and the poles fixed, the numerator is a 3-tap differentiator and misses by 0.17 dB.
//
// Arithmetic contract
// -------------------
// * Input x: int32_t in any unit (Q27 volts for the band-pass, picoamperes for the TIA).
//   Output y: int32_t Q27 volts.
// * Coefficients: int32_t with S fractional bits (QS; S <= 29, so |a1| < 2 fits as Q2.29). The
//   designer picks the largest S for which sum|b_k| + |a1| + |a2| <= 2^31 (checked here); then
//   every term and the sum fit: |acc| <= 2^31 * 2^31 = 2^62 for any int32 x and y.
// * Accumulator: int64_t, exact (no intermediate rounding). Direct Form I, so the state is the
//   last three inputs and the last two outputs, all int32_t: no internal node can overflow.
// * Rounding: once, at the output, half up (fx::shr_round), with first-order error feedback: the
//   fraction dropped at sample n-1 (e, int64_t, in [-2^(S-1), 2^(S-1))) is added to the
//   accumulator at sample n, so the rounding error is shaped by (1 - z^-1): zero at DC, -22 dB at
//   5 kHz. Without it a 1 V DC step left an 81 LSB zero-input limit cycle in the 5 kHz band-pass;
//   with it the output settles to exactly 0 (tests/dsp/bandpass_test.cpp).
// * Saturation: the output is clamped to [lo, hi] (the stage's rails in Q27) before it is stored
//   as state, as a real op-amp's would be. |acc| <= 2^62 + 2^28, so shr_round cannot overflow.
// * Why DF-I (not state-space): coefficient quantisation at S = 29 moves the 5 kHz pole pair by
//   < 1 mHz; the integer section agrees with its double twin to 127 dB SNR at f0 = 5 kHz (the
//   residue is coefficient quantisation, 0.16 uV rms), 16 dB below the quietest noise the
//   band-pass ever sees (shot noise of the 2 nA dark current: ~1 uV rms at its 5 kHz output).
//   Nothing is gained from a less sensitive structure.
#ifndef HC_DSP_BIQUAD_HPP
#define HC_DSP_BIQUAD_HPP

#include <stdint.h>

#include <complex>
#include <functional>
#include <vector>

#include "dsp/digest.hpp"
#include "dsp/fixed.hpp"

namespace hc {

struct BiquadCoeffs {
  int32_t b0 = 0, b1 = 0, b2 = 0, b3 = 0;  // numerator, QS
  int32_t a1 = 0, a2 = 0;                  // denominator (a0 = 2^S implied), QS
  unsigned shift = 29;                     // S, 1..29
  int32_t lo = fx::kInt32Min;              // output rails (Q27 volts)
  int32_t hi = fx::kInt32Max;
};

class Biquad {
 public:
  Biquad() = default;
  // Throws std::invalid_argument if the coefficients break the contract above (the message names
  // `what`, the block that designed them).
  explicit Biquad(const BiquadCoeffs& c, const char* what = "biquad");

  void reset() {
    x1_ = x2_ = x3_ = y1_ = y2_ = 0;
    e_ = 0;
  }

  int32_t process(int32_t x) {
    int64_t acc = fx::mul32x32(c_.b0, x);
    acc += fx::mul32x32(c_.b1, x1_);
    acc += fx::mul32x32(c_.b2, x2_);
    acc += fx::mul32x32(c_.b3, x3_);
    acc -= fx::mul32x32(c_.a1, y1_);
    acc -= fx::mul32x32(c_.a2, y2_);
    acc += e_;  // first-order error feedback: the fraction dropped last time
    const int64_t r = fx::shr_round(acc, c_.shift);
    e_ = acc - r * (int64_t{1} << c_.shift);
    const int32_t y = static_cast<int32_t>(fx::clamp64(r, c_.lo, c_.hi));
    x3_ = x2_;
    x2_ = x1_;
    x1_ = x;
    y2_ = y1_;
    y1_ = y;
    return y;
  }

  void digest(Digest& d) const {
    d.i32(x1_);
    d.i32(x2_);
    d.i32(x3_);
    d.i32(y1_);
    d.i32(y2_);
    d.i64(e_);
  }

  const BiquadCoeffs& coeffs() const { return c_; }

 private:
  BiquadCoeffs c_;
  int32_t x1_ = 0, x2_ = 0, x3_ = 0, y1_ = 0, y2_ = 0;
  int64_t e_ = 0;  // rounding residual, in [-2^(S-1), 2^(S-1))
};

// Construction-time design helpers (double precision; never used in a process path).
namespace afe_design {

using cplx = std::complex<double>;

// Frequency response of sum_k b[k] z^-k / sum_k a[k] z^-k at f_hz (a[0] included).
cplx response(const std::vector<double>& b, const std::vector<double>& a, double f_hz,
              double fs_hz);

// The same from quantised integer coefficients: b, a scaled by 2^-S (a0 = 1).
cplx response(const BiquadCoeffs& c, double f_hz, double fs_hz);

// Matched poles of an analog pair s^2 + (w0/q) s + w0^2 (impulse invariance of the poles):
// returns {1, a1, a2}. Requires q > 0.5 (complex pair).
std::vector<double> matched_pole_pair(double f0_hz, double q, double fs_hz);

// Least-squares numerator for fixed poles a: B(z) = dc + (1 - z^-1) C(z), `taps` coefficients,
// minimising the relative complex error |B/A / H - 1|^2 over 200 log-spaced (20 Hz..f_hi) plus
// 200 linearly spaced (..f_hi) frequencies. `dc` is B(1), the exact DC value A(1)·H(0).
std::vector<double> fit_numerator(const std::vector<double>& a,
                                  const std::function<cplx(double)>& target, unsigned taps,
                                  double dc, double f_hi_hz, double fs_hz);

// Quantise b (up to 4 taps, in output-LSB per input-LSB) and a = {1, a1, a2} at the largest
// S <= max_shift meeting the contract; the sum of the quantised b is forced to round(dc_sum·2^S)
// (0 keeps a zero at DC exact). Rails in Q27.
BiquadCoeffs quantise(const std::vector<double>& b, const std::vector<double>& a, double dc_sum,
                      unsigned max_shift, int32_t lo, int32_t hi);

}  // namespace afe_design
}  // namespace hc

#endif  // HC_DSP_BIQUAD_HPP
