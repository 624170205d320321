// The chain's reference twin: every block's double-precision twin, composed exactly as Chain
// composes the bit-exact blocks (same envelope points, same schedule). It answers "is the
// fixed-point chain right?": its ADC codes and lock-in voltages are compared with Chain's within
// stated bounds (tests/dsp/chain_test.cpp).
#ifndef HC_DSP_CHAIN_REF_HPP
#define HC_DSP_CHAIN_REF_HPP

#include <vector>

#include "dsp/adc_ref.hpp"
#include "dsp/bandpass_ref.hpp"
#include "dsp/chain.hpp"
#include "dsp/lockin_ref.hpp"
#include "dsp/pll_ref.hpp"
#include "dsp/synthesis_ref.hpp"
#include "dsp/tia_ref.hpp"

namespace hc {

struct ChainRefConversion {
  uint32_t sample;
  int channel;
  int code;
  double v;  // volts
};

struct ChainRefFrame {
  uint64_t index = 0;
  std::vector<ChainRefConversion> conversions;
  bool locked[kNumCarriers] = {false, false};
  double freq_hz[kNumCarriers] = {0, 0};
};

class ChainRef {
 public:
  explicit ChainRef(const ChainParams& p);
  void run_frame(const PointSource& src, ChainRefFrame& out);

 private:
  ChainParams p_;
  SynthesisRef synth_;
  std::vector<TiaRef> tia_;
  std::vector<BandpassRef> bp_;
  std::vector<PllRef> pll_;
  std::vector<LockinRef> lockin_;
  AdcRef adc_;
  AdcSchedule schedule_;
  uint64_t n_ = 0;
  uint64_t next_point_ = 0;
  uint64_t frames_ = 0;
};

}  // namespace hc

#endif  // HC_DSP_CHAIN_REF_HPP
