// Double-precision reference twin of the ADC quantizer (dsp/adc.hpp), from the same AdcParams.
//
// code = floor((V + offset * LSB) * (1 + gain) * 1024 / Vref), clipped to 0..1023, for the ideal
// shape; with a transition table, code = #{k : (V + offset * LSB) * (1 + gain) >= T[k]} with the
// table's levels taken as double volts. Noise: N(0, (noise_lsb * LSB)^2) added to V, from a
// Box-Muller transform of xoshiro256** uniforms (an independent generator: the twin's noise is
// compared statistically, not sample by sample).
#ifndef HC_DSP_ADC_REF_HPP
#define HC_DSP_ADC_REF_HPP

#include <cstdint>
#include <vector>

#include "dsp/adc.hpp"
#include "dsp/prng.hpp"

namespace hc {

class AdcRef {
 public:
  explicit AdcRef(const AdcParams& p);
  void reset();
  // One conversion of a voltage in volts.
  int convert(double v_volts);
  int convert_q27(int32_t v_q27) { return convert(volts_from_q27(v_q27)); }
  int process(double v_volts) { return convert(v_volts); }
  // V * 1024 / Vref after offset and gain, before floor: the twin's exact-tie diagnostic.
  double code_real(double v_volts) const;

 private:
  AdcParams p_;
  double lsb_v_;
  std::vector<double> t_v_;  // levels T[1..1023] in volts (empty = ideal)
  prng::Xoshiro256ss rng_;
  bool have_spare_;
  double spare_;
  double gauss();
};

}  // namespace hc

#endif  // HC_DSP_ADC_REF_HPP
