#include "dsp/chain.hpp"

namespace hc {

namespace {

ChainParams with_carriers(double f0, double f1) {
  ChainParams p;
  p.nominal_hz[0] = f0;
  p.nominal_hz[1] = f1;
  p.synth.led[0].freq_mhz = static_cast<uint64_t>(f0 * 1000.0 + 0.5);
  p.synth.led[1].freq_mhz = static_cast<uint64_t>(f1 * 1000.0 + 0.5);
  // The two LEDs are driven by independent oscillators: start them at unrelated phases.
  p.synth.led[1].phase0 = 0x5A3C96E1u;
  // Each sample carries the LED's on-fraction over the sample interval (a one-sample box
  // filter): the naive sampled square aliases its high harmonics exactly onto the other carrier
  // at -40 dBc for whole-kHz carriers (docs/dsp/synthesis.md), which the analog system does not.
  for (auto& led : p.synth.led) led.area_sampled = true;
  return p;
}

BandpassParams bandpass_for(const ChainParams& p, int c) {
  BandpassParams b = p.bandpass;
  b.f0_hz = p.nominal_hz[c];
  return b;
}

PllParams pll_for(const ChainParams& p, int c) {
  PllParams q = p.pll;
  q.carrier_hz = p.nominal_hz[c];
  return q;
}

}  // namespace

ChainParams ChainParams::xy_table() {
  return with_carriers(11000.0, 17000.0);
}
ChainParams ChainParams::robot() {
  return with_carriers(5000.0, 11000.0);
}

ChainParams resolved(const ChainParams& p) {
  ChainParams r = p;
  r.synth.noise.rf_ohm = p.tia.rf_ohm;  // one feedback resistor: the TIA's
  return r;
}

Chain::Chain(const ChainParams& p) : p_(resolved(p)), synth_(p_.synth), adc_(p_.adc, p_.schedule) {
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) tia_.emplace_back(p_.tia);
  for (int c = 0; c < kNumCarriers; ++c) {
    pll_.emplace_back(pll_for(p_, c));
    for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
      bp_.emplace_back(bandpass_for(p_, c));
      lockin_.emplace_back(p_.lockin);
    }
  }
  reset();
}

void Chain::reset() {
  synth_.reset();
  for (auto& t : tia_) t.reset();
  for (auto& b : bp_) b.reset();
  for (auto& q : pll_) q.reset();
  for (auto& l : lockin_) l.reset();
  adc_.reset();
  n_ = 0;
  next_point_ = 0;
  frames_ = 0;
  for (int c = 0; c < kNumCarriers; ++c) {
    locked_[c] = false;
    word_[c] = 0;
    metric_[c] = 0;
  }
}

void Chain::run_frame(const PointSource& src, ChainFrame& out) {
  out.index = frames_;
  out.conversions.clear();
  out.trace.clear();
  int32_t i_pd[kNumPhotodiodes];
  int32_t bp[kNumChannels];
  int32_t v_out[kNumChannels];
  const uint64_t frame_start = n_;
  for (uint32_t s = 0; s < kSamplesPerFrame; ++s, ++n_) {
    while (synth_.needs_point()) synth_.push(src(next_point_++));
    synth_.process(i_pd);
    for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
      const int32_t v = tia_[static_cast<size_t>(pd)].process(i_pd[pd]);
      for (int c = 0; c < kNumCarriers; ++c) {
        const int ch = channel_of(c, pd);
        bp[ch] = bp_[static_cast<size_t>(ch)].process(v);
      }
    }
    for (int c = 0; c < kNumCarriers; ++c) {
      const int b = channel_of(c, 0);
      const int32_t sum = fx::sat32(static_cast<int64_t>(bp[b]) + bp[b + 1] + bp[b + 2]);
      const PllOut o = pll_[static_cast<size_t>(c)].process(sum);
      for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
        v_out[b + pd] =
            lockin_[static_cast<size_t>(b + pd)].process(bp[b + pd], o.ref_i, o.ref_sin_q15);
      }
      locked_[c] = o.locked;
      word_[c] = o.freq_word;
      metric_[c] = o.lock_metric;
    }
    const int ch = adc_.process(n_, v_out);
    if (ch != kAdcIdle) {
      out.conversions.push_back(
          ChainConversion{static_cast<uint32_t>(n_ - frame_start), ch, adc_.code(ch), v_out[ch]});
    }
    if (p_.trace_decimation != 0 && n_ % p_.trace_decimation == 0) {
      PllTracePoint t;
      t.sample = n_;
      for (int c = 0; c < kNumCarriers; ++c) {
        t.freq_word[c] = word_[c];
        t.lock_metric[c] = metric_[c];
        t.locked[c] = locked_[c];
      }
      out.trace.push_back(t);
    }
  }
  for (int c = 0; c < kNumCarriers; ++c) {
    out.locked[c] = locked_[c];
    out.freq_word[c] = word_[c];
    out.lock_metric[c] = metric_[c];
  }
  Digest d;
  digest(d);
  out.state_digest = d.value();
  ++frames_;
}

void Chain::digest(Digest& d) const {
  d.u64(n_);
  synth_.digest(d);
  for (const auto& t : tia_) t.digest(d);
  for (const auto& b : bp_) b.digest(d);
  for (const auto& q : pll_) q.digest(d);
  for (const auto& l : lockin_) l.digest(d);
  adc_.digest(d);
}

}  // namespace hc
