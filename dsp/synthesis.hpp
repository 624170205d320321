// Stimulus synthesis: the photocurrent of the three photodiodes (Ph_l, Ph_r, Ph_m) at kFs.
//
//   i_pd[n] = sum_k env[pd][k](n) * led_k(n)                          (LED k on/off square)
//           + amb[pd](n) * (1 + flicker(n) + ballast(n) + pwm(n))     (ambient and its disturbers)
//           + dark + noise[pd](n)
//
// Envelopes (peak photocurrent while an LED is on, and ambient DC) arrive as one SynthesisPoint
// every kSamplesPerEnvelope = 400 samples and are linearly interpolated: sample 400j + m
// (0 <= m < 400) uses points j and j+1, so the block needs one point of look-ahead. The caller
// pushes points while needs_point() is true (two before the first sample, then one per segment).
//
// Arithmetic contract
// -------------------
// * Currents: int32 picoamperes. Every envelope value is checked at push() to lie in
//   [0, kSynthesisMaxPointPa] (500 uA) and dark in [0, 100 uA], so the sum of two LEDs, the
//   ambient at twice its DC and the dark current is below 2^31; the output is still saturated
//   with sat32.
// * Interpolation: exact integer, v(m) = a + floor(((b - a) * m + 200) / 400) (round half up),
//   computed incrementally (quotient and remainder, no division per sample). Exact at every
//   point (m = 0) and at midpoints (m = 200: a + round_half_up((b - a) / 2)).
// * LED carriers: hc::nco::Nco with w = freq_word(f_mHz, kFs); the LED is on while the 32-bit
//   phase is < duty_threshold (0x80000000 = 50 %), so its fundamental is in phase with
//   sin_q15(phase). Naive square (not band-limited): see docs/dsp/synthesis.md for the aliases.
//   With area_sampled the LED term is shr_round(env * f_q30, 30), f_q30 = the on-fraction of the
//   phase interval [phase - floor(w/2), phase - floor(w/2) + w), rounded to Q30 by one uint64
//   division ((overlap << 30) + w/2) / w on edge samples only (overlap < 2^31, shifted < 2^61);
//   the LED counts as on for the noise sigma when f >= 1/2.
// * Ambient modulation m(n), Q30 in int64 (1.0 = 2^30):
//     flicker  = shr_round(depth_q15 * sum_h a_h_q15 * sin_q15(h * phase), 15)
//                (each product Q30, sum of <= 8 terms < 2^34, times depth < 2^49);
//     ballast  = depth_q15 * sin_q15(phase)                           (Q30);
//     pwm      = pwm_on_q30 while the lamp's phase < its threshold, else pwm_off_q30, with
//                on = 2 depth (1 - D), off = -2 depth D (zero mean for any duty D);
//   construction checks peak |m| <= 1, so the ambient light never goes negative.
//   Ambient term = amb + shr_round(amb * m, 30)   (amb < 2^29, |m| <= 2^30: product < 2^59).
// * Noise: variance per sample (2 q I + S_floor) * kFs / 2 in pA^2, S_floor = 4kT/Rf + i_amp^2.
//   sigma_q16 = isqrt64(k_shot_q32 * I_pA + floor_q32) (both constants in Q32 of pA^2, designed
//   in double at construction, exposed by coeffs()); noise = Xoshiro256ss(seed, pd)
//   .gauss_scaled(sigma_q16) (Irwin-Hall(4), rounded half away from zero). I is the
//   instantaneous current with the LEDs on or off: four sigmas per photodiode (one per LED state
//   combination) are computed once per segment from the segment's start point (ambient at its
//   DC, disturbers ignored). With noise disabled the output is seed-independent and the RNGs are
//   neither advanced nor digested.
// * No floating point in push()/process(); all wrap-arounds are on uint32 phases (defined).
#ifndef HC_DSP_SYNTHESIS_HPP
#define HC_DSP_SYNTHESIS_HPP

#include <stddef.h>
#include <stdint.h>

#include <vector>

#include "dsp/digest.hpp"
#include "dsp/nco.hpp"
#include "dsp/prng.hpp"
#include "dsp/units.hpp"

namespace hc {

static const int kNumPhotodiodes = 3;  // Ph_l, Ph_r, Ph_m
static const int kNumCarriers = 2;
static const int kMaxFlickerHarmonics = 8;
static const int32_t kSynthesisMaxPointPa = 500000000;  // 500 uA per envelope value
static const int32_t kSynthesisMaxDarkPa = 100000000;   // 100 uA
static const int32_t kQ15One = 32768;                   // 1.0 in the Q15 parameters (int32)

// One LED carrier (the same LED is seen by all three photodiodes).
struct LedParams {
  uint64_t freq_mhz = 11000000;           // carrier frequency, millihertz; 0 < f < kFs / 2
  uint32_t duty_threshold = 0x80000000u;  // on while phase < threshold (2^31 = 50 %); > 0
  uint32_t phase0 = 0;                    // phase of sample 0 (full turn = 2^32)
  // false: naive square, the LED's state at the sample instant (all harmonics alias).
  // true: area-sampled, the on-fraction of the sample interval centred on the instant (a
  // one-sample box filter: aliases landing near a carrier drop by ~40 dB, fundamental -0.01 dB
  // at 11 kHz). See docs/dsp/synthesis.md.
  bool area_sampled = false;
};

// Mains flicker of the ambient light at twice the mains frequency, with harmonics.
struct FlickerParams {
  uint64_t mains_mhz = 50000;  // mains frequency, millihertz (flicker fundamental = 2x)
  int32_t depth_q15 = 3277;    // modulation depth of the fundamental, Q15 of ambient DC (10 %)
  // Relative amplitudes of harmonics 1..N of the flicker (Q15 in int32, 32768 = 1.0, signed:
  // a negative value inverts that harmonic). At most kMaxFlickerHarmonics.
  std::vector<int32_t> harmonics_q15 = {32768, 3277, 983};  // 1, 0.1, 0.03
  uint32_t phase0 = 0;

  // Incandescent / halogen lamp: thermal inertia leaves ~10 % flicker at 100 Hz, small harmonics.
  static FlickerParams incandescent() { return FlickerParams(); }
  static FlickerParams off() {
    FlickerParams p;
    p.depth_q15 = 0;
    return p;
  }
};

// Fluorescent lamp on an electronic ballast: a tone on the ambient light.
struct BallastParams {
  uint64_t freq_mhz = 40000000;  // 40 kHz; 0 < f < kFs / 2
  int32_t depth_q15 = 0;         // Q15 of ambient DC; 0 disables
  uint32_t phase0 = 0;

  static BallastParams fluorescent() {
    BallastParams p;
    p.depth_q15 = 3277;  // 10 %
    return p;
  }
};

// LED lamp dimmed by PWM: a zero-mean square on the ambient light (on 2 d (1-D), off -2 d D).
struct PwmParams {
  uint64_t freq_mhz = 1000000;            // 1 kHz; 0 < f < kFs / 2
  uint32_t duty_threshold = 0x80000000u;  // lamp on while phase < threshold; > 0
  int32_t depth_q15 = 0;                  // half the peak-to-peak swing, Q15 of ambient DC
  uint32_t phase0 = 0;

  static PwmParams led_lamp() {
    PwmParams p;
    p.depth_q15 = 16384;  // light swings between 0.5 and 1.5 of its mean
    return p;
  }
};

// Shot noise of the total photocurrent plus the TIA's current-noise floor.
struct NoiseParams {
  bool enabled = true;
  uint64_t seed = 1;             // photodiode pd uses Xoshiro256ss(seed, stream = pd)
  double temperature_k = 300.0;  // of the feedback resistor (thermal noise 4kT/Rf)
  double rf_ohm = 100e3;         // must match the TIA's Rf (docs/dsp.md)
  // Input-referred amplifier floor, pA/sqrt(Hz): i_n plus e_n * 2 pi f C_pd at the carriers
  // (20 nV/sqrt(Hz) * 2 pi * 17 kHz * 70 pF = 0.15 pA/sqrt(Hz)).
  double amp_floor_pa_rthz = 0.15;
};

struct SynthesisParams {
  LedParams led[kNumCarriers] = {{11000000, 0x80000000u, 0, false},
                                 {17000000, 0x80000000u, 0, false}};
  int32_t dark_pa = 2000;  // BPV22F dark current, 2 nA
  FlickerParams flicker;
  BallastParams ballast;
  PwmParams pwm;
  NoiseParams noise;
};

// One envelope point (every kSamplesPerEnvelope samples), picoamperes.
struct SynthesisPoint {
  int32_t env[kNumPhotodiodes][kNumCarriers];  // peak photocurrent while LED k is on
  int32_t ambient[kNumPhotodiodes];            // ambient DC
};

// The integer design (recorded in vector sets).
struct SynthesisCoeffs {
  uint32_t led_word[kNumCarriers];
  uint32_t led_threshold[kNumCarriers];
  uint32_t flicker_word;  // of the flicker fundamental (2x mains)
  uint32_t ballast_word;
  uint32_t pwm_word;
  uint32_t pwm_threshold;
  int64_t pwm_on_q30;
  int64_t pwm_off_q30;
  int64_t k_shot_q32;  // round(q * kFs * 1e12 * 2^32): sigma_q16^2 per pA of current
  int64_t floor_q32;   // round(S_floor * kFs / 2 * 1e24 * 2^32): sigma_q16^2 of the floor
};

class Synthesis {
 public:
  explicit Synthesis(const SynthesisParams& p);

  // Back to the state after construction: phases at phase0, RNGs reseeded, no points.
  void reset();

  // True while the current segment's end point is unknown (twice at start, then once every
  // kSamplesPerEnvelope samples). process() must not be called then.
  bool needs_point() const { return !have_end_; }
  // Queue the next envelope point. Throws std::invalid_argument for a value out of range and
  // std::logic_error if the segment already has its end point.
  void push(const SynthesisPoint& pt);

  // One sample: i_pd[pd] in pA. Throws std::logic_error if needs_point().
  void process(int32_t i_pd[kNumPhotodiodes]);
  // n samples into out[0..n); every sample must lie in a segment whose end point is known.
  void process_block(int32_t (*out)[kNumPhotodiodes], size_t n);

  const SynthesisCoeffs& coeffs() const { return c_; }
  const SynthesisParams& params() const { return p_; }
  // Samples produced since reset().
  uint64_t sample_index() const { return n_; }
  // Noise sigma (Q16 pA) of photodiode pd for LED-state mask (bit k = LED k on), current segment.
  int64_t sigma_q16(int pd, unsigned mask) const { return sigma_q16_[pd][mask & 3u]; }
  // sigma_q16 for a total current of i_pa (the formula used at each segment start).
  int64_t sigma_q16_for(int64_t i_pa) const;

  void digest(Digest& d) const;

 private:
  // Exact incremental linear interpolation over one segment.
  struct Interp {
    int32_t base;
    int64_t q;   // floor((diff * m + 200) / 400)
    int32_t r;   // remainder, 0 <= r < 400
    int64_t dq;  // floor(diff / 400)
    int32_t dr;  // diff - 400 * dq
  };
  static void interp_start(Interp& s, int32_t a, int32_t b);
  static void interp_step(Interp& s);

  SynthesisParams p_;
  SynthesisCoeffs c_{};
  int n_harm_;
  int32_t harm_q15_[kMaxFlickerHarmonics];

  nco::Nco led_[kNumCarriers];
  nco::Nco flicker_;
  nco::Nco ballast_;
  nco::Nco pwm_;
  prng::Xoshiro256ss rng_[kNumPhotodiodes] = {prng::Xoshiro256ss(0), prng::Xoshiro256ss(0),
                                              prng::Xoshiro256ss(0)};

  bool have_start_;
  bool have_end_;
  uint32_t m_;  // position in the segment, 0..kSamplesPerEnvelope-1
  uint64_t n_;
  SynthesisPoint start_;
  SynthesisPoint end_;
  Interp env_[kNumPhotodiodes][kNumCarriers];
  Interp amb_[kNumPhotodiodes];
  int64_t sigma_q16_[kNumPhotodiodes][4];
};

// On-fraction (Q30, 2^30 = 1) of the phase interval of one sample centred on `phase`, for an LED
// with word w that is on while phase < thr (the area-sampled square).
int64_t led_area_fraction_q30(uint32_t phase, uint32_t w, uint32_t thr);

// Throws std::invalid_argument naming the first bad parameter ("synthesis.led[0].freq_mhz ...").
void validate(const SynthesisParams& p);

}  // namespace hc

#endif  // HC_DSP_SYNTHESIS_HPP
