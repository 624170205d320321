// Lock-in demodulator: mixer with the PLL's in-phase reference -> 2nd-order Butterworth low-pass
// (the shield's Sallen-Key stage) -> output gain -> clip to the rails (the ADC's 0..5 V input).
// One instance per photodiode and carrier (3 x 2). Design and measured figures: docs/dsp/lockin.md.
//
// Arithmetic contract (Lockin::process, the only per-sample path)
// ---------------------------------------------------------------
// * Input v: int32 Q4.27 volts (1 V = 2^27), the band-passed photodiode signal.
//   Reference: ref_square (+1/-1; any value < 0 counts as -1, anything else as +1) and ref_sin
//   Q15 (amplitude 32767) of the same phase: SquareSampled uses only ref_square, Sine only
//   ref_sin, Square both (below).
// * Mixer, int64, Q27:
//   Square (default, switching mixer): the switch follows ref_square (+-1), except on the sample
//   where the in-phase sine crosses zero: there the reference is the mean of the square over
//   that sample, located from the sine (linear within the sample: crossing at -s / d samples from
//   now, d = s - s_prev, s = ref_sin_q15): r = 2 s / |d| (|r| < 1, Q15: r15 =
//   round_half_up(65536 s / |d|), exact integer division), used when 2 |s| < |d|; then
//   m = round_half_up(v * r15 / 2^15). Why: a sampled +-1 square aliases its k-th harmonic onto
//   the other carrier (at 400 kHz the 17 kHz square's 117th lands on 11 kHz: -41 dB, a DC
//   product); the box-filtered edge makes aliases fall as 1/k^2 (docs/dsp/lockin.md). With
//   ref_sin_q15 = 0 always (d = 0) this is exactly SquareSampled.
//   SquareSampled: m = +v or -v from ref_square alone (negation in int64: v = INT32_MIN exact).
//   Sine (multiplier): m = round_half_up(v * ref / 32767) = floor((2 v ref + 32767) / 65534),
//   exact integer division (floor written out), |2 v ref| < 2^48. m is kept in int64.
// * Low-pass: the bilinear transform of the analog state-variable filter (trapezoidal
//   integrators, "TPT SVF"), two int64 states s1, s2 in Q51 volts (Q27 + 24 guard bits):
//     v3 = m * 2^24 - s2
//     v1 = s1 - b1 * s1 + a2 * v3
//     v2 = s2 + a2 * s1 + a3 * v3
//     s1 <- 2 v1 - s1,  s2 <- 2 v2 - s2,  y = v2   (Q51)
//   with g = tan(pi fc / fs), k = 1/Q = sqrt(2), d = 1 / (1 + g (g + k)):
//   b1 = g (g + k) d, a2 = g d, a3 = g^2 d, all in (0, 1) and small at low fc / fs (2.2e-3,
//   1.6e-3, 2.5e-6 at 100 Hz). Each is stored as an int32 mantissa in [2^30, 2^31) with its own
//   right shift (31 significant bits at any fc; shift capped at 62, below ~0.1 Hz the mantissa
//   shrinks), so the poles are placed to ~1e-9 relative -- unlike Direct Form coefficients
//   (1 - 2 r cos w) whose information sits in the last bits at fc / fs = 2.5e-4.
//   Why this structure: the states move by small increments (a2 * v3 ~ 1e-3 of the input), and
//   the DC gain is exactly 1 whatever the rounded coefficients (at rest v3 = 0 forces y = m).
// * Every coefficient product int64 x int32 is exact (fx::mul64x32_shr_round in dsp/fixed.hpp)
//   and rounded half up once, to Q51 (the 24 guard bits make the rounding noise of the states
//   ~1e-7 Q27 LSB).
// * Output: o = round_half_up(y * gain) to Q27 (gain as mantissa / shift, same exact product),
//   then clamped to [rail_lo, rail_hi] (Q27) in int64 and returned as int32.
// * Ranges: |m| <= 2^31 * 32768 / 32767 (16 V); the states' gains from m are a few units
//   (Butterworth: no resonance), so |v3|, |s1|, |s2| stay far below 2^58 (tested with
//   full-scale squares at 0 .. 199 kHz and random +-16 V); fx::mul64x32_shr_round needs |x| < 2^62.
// * No floating point, no libm, no allocation in process(). Coefficients: coeffs().
#ifndef HC_DSP_LOCKIN_HPP
#define HC_DSP_LOCKIN_HPP

#include <complex>
#include <cstdint>

#include "dsp/digest.hpp"
#include "dsp/fixed.hpp"
#include "dsp/units.hpp"

namespace hc {

enum class MixerKind {
  Square,         // switching mixer (CD4066 switch driven by the CD4046 VCO): ref_square, with
                  // the switching instant located within the sample from ref_sin_q15
  SquareSampled,  // the same switch sampled naively: +-1 from ref_square only (aliases)
  Sine,           // four-quadrant multiplier, AD633-class: ref_sin_q15
};

// Q of the 2nd-order Butterworth low-pass (unity-gain Sallen-Key with C1 = 2 C2).
static const double kLockinLpfQ = 0.70710678118654752;
// Guard bits of the low-pass states above Q27: states are Q51.
static const unsigned kLockinGuardBits = 24;

struct LockinParams {
  // Low-pass cut-off (-3 dB), Hz; 0 < lpf_hz < kFs / 2. Default 100 Hz: the firmware's 100 Hz
  // frames average 10 samples per channel; 100 Hz gives >= 70 dB at the 6 kHz carrier spacing.
  double lpf_hz = 100.0;
  // Output-stage DC gain, V/V; 0 < gain <= 1e6. Default 50: 100 nA of LED signal -> ~2 V at the
  // ADC (docs/dsp.md, "Default analog design").
  double gain = 50.0;
  // Output rails, V; -16 < rail_lo_v < rail_hi_v < 16 (the Q4.27 range). Default 0 V .. 5 V, the
  // single-supply op-amp and the ADC's range (AVcc = 5 V): negative outputs clip at 0.
  double rail_lo_v = 0.0;
  double rail_hi_v = 5.0;
  // Mixer: switching (default, the shield's CD4066) or multiplier.
  MixerKind mixer = MixerKind::Square;
};

// A positive coefficient c = mant / 2^shift.
struct LockinCoeff {
  int32_t mant;
  uint32_t shift;
  double value() const;
};

// The integer coefficients (recorded by vector sets): low-pass b1, a2, a3, output gain, rails.
struct LockinCoeffs {
  LockinCoeff b1, a2, a3;
  LockinCoeff gain;  // y (Q51) * gain.mant >> (gain.shift + 24) -> Q27
  int32_t rail_lo_q27, rail_hi_q27;
};

namespace lockin_detail {

// floor(a / b) for b > 0 (C++ '/' truncates toward zero).
inline int64_t floor_div(int64_t a, int64_t b) {
  const int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

}  // namespace lockin_detail

class Lockin {
 public:
  // Throws std::invalid_argument naming the parameter ("lockin.gain must be ...").
  explicit Lockin(const LockinParams& p = LockinParams());

  void reset() {
    s1_ = 0;
    s2_ = 0;
    prev_sin_ = 0;
  }

  // One sample at kFs: v (Q27 V) and the reference -> output-stage voltage (Q27 V, clipped).
  int32_t process(int32_t v_q27, int32_t ref_square, int16_t ref_sin_q15) {
    return filter(mix(v_q27, ref_square, ref_sin_q15));
  }

  // process() without the output stage: the same state update, for samples whose output nobody
  // reads (the chain needs the output only at the ADC's sample-and-hold instants).
  void update(int32_t v_q27, int32_t ref_square, int16_t ref_sin_q15) {
    (void)lowpass(mix(v_q27, ref_square, ref_sin_q15));
  }

  // The two halves of process(), public so that tests can see the mixer output.
  // mix: v x reference, Q27 V in int64 (updates the Square mixer's last-sine state).
  int64_t mix(int32_t v_q27, int32_t ref_square, int16_t ref_sin_q15) {
    if (mixer_ == MixerKind::Sine) {
      const int64_t p = static_cast<int64_t>(v_q27) * ref_sin_q15;
      return lockin_detail::floor_div(2 * p + 32767, 65534);
    }
    int64_t m = ref_square < 0 ? -static_cast<int64_t>(v_q27) : static_cast<int64_t>(v_q27);
    if (mixer_ == MixerKind::Square) {
      const int32_t s = ref_sin_q15;
      const int32_t d = s - prev_sin_;
      const int32_t ad = d < 0 ? -d : d;
      prev_sin_ = ref_sin_q15;
      if (2 * (s < 0 ? -s : s) < ad) {  // the zero crossing lies within this sample
        const int64_t r15 = lockin_detail::floor_div(2 * 65536 * static_cast<int64_t>(s) + ad,
                                                     2 * static_cast<int64_t>(ad));
        m = fx::shr_round(static_cast<int64_t>(v_q27) * r15, 15);
      }
    }
    return m;
  }

  // filter: mixer output (Q27, int64) -> low-pass -> gain -> rails, Q27 V.
  int32_t filter(int64_t m) {
    const int64_t v2 = lowpass(m);
    const int64_t o = fx::mul64x32_shr_round(v2, c_.gain.mant, c_.gain.shift + kLockinGuardBits);
    return static_cast<int32_t>(fx::clamp64(o, c_.rail_lo_q27, c_.rail_hi_q27));
  }

  // One step of the low-pass: updates the states, returns its output y (Q51 V).
  int64_t lowpass(int64_t m) {
    using fx::mul64x32_shr_round;
    const int64_t v3 = m * (int64_t{1} << kLockinGuardBits) - s2_;
    const int64_t v1 = s1_ - mul64x32_shr_round(s1_, c_.b1.mant, c_.b1.shift) +
                       mul64x32_shr_round(v3, c_.a2.mant, c_.a2.shift);
    const int64_t v2 = s2_ + mul64x32_shr_round(s1_, c_.a2.mant, c_.a2.shift) +
                       mul64x32_shr_round(v3, c_.a3.mant, c_.a3.shift);
    s1_ = 2 * v1 - s1_;
    s2_ = 2 * v2 - s2_;
    return v2;
  }

  // The low-pass states, Q51 V (checkpoints and tests).
  int64_t state1() const { return s1_; }
  int64_t state2() const { return s2_; }

  void digest(Digest& d) const {
    d.i64(s1_);
    d.i64(s2_);
    d.i32(prev_sin_);
  }

  const LockinParams& params() const { return p_; }
  const LockinCoeffs& coeffs() const { return c_; }

  // Low-pass response (mixer output -> y, before gain) at f_hz, evaluated in double from the
  // quantised coefficients: H(z) = C (zI - A)^-1 B + D of the recursion above (design/test aid).
  std::complex<double> lpf_response(double f_hz) const;

 private:
  LockinParams p_;
  LockinCoeffs c_;
  MixerKind mixer_;
  int64_t s1_ = 0, s2_ = 0;
  int32_t prev_sin_ = 0;  // last ref_sin_q15 (Square mixer's crossing location)
};

}  // namespace hc

#endif  // HC_DSP_LOCKIN_HPP
