// Double-precision reference twin of Synthesis (dsp/synthesis.hpp), from the same params.
//
// Same streaming interface (needs_point / push / process), outputs in pA as double. It models
// the same design: frequency words and thresholds come from the integer design (freq_word), and
// its phases are doubles in turns advanced by word / 2^32. Every such phase is a multiple of
// 2^-32 below 2, which a double holds exactly, so the LED and PWM edges fall on the same samples
// as in the bit-exact model; the differences left are the sine table, the interpolation and
// product roundings (bounded in docs/dsp/synthesis.md). Noise is not synthesised (noise-free
// comparison); sigma_pa() gives the analytic noise sigma instead.
#ifndef HC_DSP_SYNTHESIS_REF_HPP
#define HC_DSP_SYNTHESIS_REF_HPP

#include <stdint.h>

#include "dsp/synthesis.hpp"

namespace hc {

class SynthesisRef {
 public:
  explicit SynthesisRef(const SynthesisParams& p);

  void reset();
  bool needs_point() const { return !have_end_; }
  void push(const SynthesisPoint& pt);
  // One sample, noise-free: i_pd[pd] in pA.
  void process(double i_pd[kNumPhotodiodes]);

  // sqrt(q I fs + S_floor fs / 2) in pA for a total current of i_pa.
  double sigma_pa(double i_pa) const;
  // The ambient modulation m(n) of the sample that process() produced last (1.0 = 100 %).
  double last_modulation() const { return last_mod_; }

 private:
  SynthesisParams p_;
  double led_inc_[kNumCarriers];
  double led_thr_[kNumCarriers];
  double flicker_inc_, ballast_inc_, pwm_inc_, pwm_thr_;
  double led_ph_[kNumCarriers];
  double flicker_ph_, ballast_ph_, pwm_ph_;
  double s_floor_;  // pA^2 / Hz
  bool have_start_, have_end_;
  uint32_t m_;
  SynthesisPoint start_{}, end_{};
  double last_mod_;
};

}  // namespace hc

#endif  // HC_DSP_SYNTHESIS_REF_HPP
