// The whole demodulator shield, composed: synthesis -> TIA -> band-pass per carrier -> PLL per
// carrier (fed by the sum of the three photodiodes' band-passed signals) -> lock-in per
// photodiode and carrier -> ADC through its multiplexer schedule. docs/dsp.md has the diagram.
//
// Arithmetic contract: that of each block (see their headers); the composition adds only the
// PLL input sum, sat32(bp_l + bp_r + bp_m) in Q27 volts (three values of at most the band-pass
// rail each, so saturation never triggers at the default rails). Channel c of the ADC carries
// carrier c / 3, photodiode c % 3 (ch = 3 * carrier + photodiode).
//
// The chain is streaming: run_frame() produces one 10 ms frame (kSamplesPerFrame samples),
// pulling envelope points from a PointSource as the synthesis needs them.
#ifndef HC_DSP_CHAIN_HPP
#define HC_DSP_CHAIN_HPP

#include <stdint.h>

#include <functional>
#include <memory>
#include <vector>

#include "dsp/adc.hpp"
#include "dsp/bandpass.hpp"
#include "dsp/digest.hpp"
#include "dsp/lockin.hpp"
#include "dsp/pll.hpp"
#include "dsp/synthesis.hpp"
#include "dsp/tia.hpp"

namespace hc {

static const int kNumChannels = kNumPhotodiodes * kNumCarriers;

inline int channel_of(int carrier, int pd) {
  return kNumPhotodiodes * carrier + pd;
}

struct ChainParams {
  SynthesisParams synth;       // LED carriers, ambient, noise
  TiaParams tia;               // one per photodiode, identical
  BandpassParams bandpass;     // q, gain, rails; f0 per carrier: bandpass_for
  PllParams pll;               // loop design; carrier_hz per carrier: pll_for
  LockinParams lockin;         // one per photodiode and carrier, identical
  AdcParams adc;               // the one converter
  AdcScheduleParams schedule;  // its multiplexer schedule
  double nominal_hz[kNumCarriers] = {11000.0, 17000.0};  // what the receiver is tuned to
  // Record the PLL state every trace_decimation samples (0 = no trace).
  uint32_t trace_decimation = 0;

  // The paper's two setups (Sensors 2017 §4 and §5): the XY table with its 11/17 kHz LED board
  // (only the 17 kHz LED lit in the experiment: the caller's envelopes say so), and the robot's
  // 5/11 kHz bar.
  static ChainParams xy_table();
  static ChainParams robot();
};

// One conversion: sample index within the frame, channel, code, and the lock-in voltage the
// sample-and-hold saw.
struct ChainConversion {
  uint32_t sample;
  int channel;
  uint16_t code;
  int32_t v_q27;
};

struct PllTracePoint {
  uint64_t sample;  // absolute sample index
  uint32_t freq_word[kNumCarriers];
  int32_t lock_metric[kNumCarriers];
  bool locked[kNumCarriers];
};

struct ChainFrame {
  uint64_t index = 0;                          // frame number since reset
  std::vector<ChainConversion> conversions;    // in time order
  bool locked[kNumCarriers] = {false, false};  // lock flags at the frame's end
  uint32_t freq_word[kNumCarriers] = {0, 0};   // NCO words at the frame's end
  int32_t lock_metric[kNumCarriers] = {0, 0};  // Q2.30 at the frame's end
  uint64_t state_digest = 0;                   // whole-chain state at the frame's end
  std::vector<PllTracePoint> trace;
};

// Envelope point j (1 kHz) on demand.
typedef std::function<SynthesisPoint(uint64_t j)> PointSource;

static const int kChainBlocks = 6;
static const char* const kChainBlockNames[kChainBlocks] = {"synthesis", "tia",    "bandpass",
                                                           "pll",       "lockin", "adc"};

// p with its derived fields filled in: the synthesis's thermal-noise Rf is the TIA's Rf.
ChainParams resolved(const ChainParams& p);

// The per-carrier rule: carrier c's band-pass is centred on, and its PLL tuned to, the LED's
// nominal carrier nominal_hz[c]; everything else comes from p.bandpass and p.pll, whose own
// f0_hz and carrier_hz are not used and keep the blocks' defaults (a vector set's manifest
// records them so, docs/vectors.md).
BandpassParams bandpass_for(const ChainParams& p, int c);
PllParams pll_for(const ChainParams& p, int c);

class Chain {
 public:
  explicit Chain(const ChainParams& p);
  void reset();
  // Runs one frame; `out` is overwritten (its vectors keep their capacity).
  void run_frame(const PointSource& src, ChainFrame& out);
  void digest(Digest& d) const;
  // State digests of each block group, in the order of kChainBlockNames: synthesis, tia,
  // bandpass, pll, lockin, adc (checkpoints of a vector set's digests stream).
  void block_digests(uint64_t out[6]) const;
  const ChainParams& params() const { return p_; }
  const AdcSchedule& schedule() const { return adc_.schedule(); }

 private:
  static const uint32_t kBlock = kSamplesPerEnvelope;  // samples per processing block
  struct Buffers {
    int32_t i_pd[kBlock][kNumPhotodiodes];
    int32_t v[kNumPhotodiodes][kBlock];
    int32_t bp[kNumChannels][kBlock];
    int32_t ref_i[kNumCarriers][kBlock];
    int16_t ref_sin[kNumCarriers][kBlock];
    int32_t v_out[kNumChannels][kBlock];
  };

  ChainParams p_;
  Synthesis synth_;
  std::vector<Tia> tia_;        // [pd]
  std::vector<Bandpass> bp_;    // [carrier * 3 + pd]
  std::vector<Pll> pll_;        // [carrier]
  std::vector<Lockin> lockin_;  // [carrier * 3 + pd]
  AdcSampler adc_;
  std::unique_ptr<Buffers> buf_;  // scratch, not state
  uint64_t n_ = 0;                // samples since reset
  uint64_t next_point_ = 0;       // next envelope point to push
  uint64_t frames_ = 0;
  bool locked_[kNumCarriers] = {false, false};
  uint32_t word_[kNumCarriers] = {0, 0};
  int32_t metric_[kNumCarriers] = {0, 0};
};

}  // namespace hc

#endif  // HC_DSP_CHAIN_HPP
