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

}  // namespace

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

Chain::Chain(const ChainParams& p)
    : p_(resolved(p)), synth_(p_.synth), adc_(p_.adc, p_.schedule), buf_(new Buffers) {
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

// The frame is processed in blocks of one envelope segment: each block runs through one stage
// at a time (synthesis, TIAs, band-passes, PLLs, lock-ins, ADC), on local copies of the stage's
// blocks so that their state lives in registers, and the three photodiodes' (or two carriers')
// identical blocks interleaved in one loop so that their independent recursions overlap in the
// CPU. No stage feeds an earlier one, so the result is the same as sample-by-sample processing.
void Chain::run_frame(const PointSource& src, ChainFrame& out) {
  out.index = frames_;
  out.conversions.clear();
  out.trace.clear();
  Buffers& b = *buf_;
  const uint64_t frame_start = n_;
  for (uint32_t blk = 0; blk < kSamplesPerFrame / kBlock; ++blk) {
    const uint64_t n0 = n_;
    while (synth_.needs_point()) synth_.push(src(next_point_++));
    synth_.process_block(b.i_pd, kBlock);
    {
      Tia t0 = tia_[0], t1 = tia_[1], t2 = tia_[2];
      for (uint32_t i = 0; i < kBlock; ++i) {
        b.v[0][i] = t0.process(b.i_pd[i][0]);
        b.v[1][i] = t1.process(b.i_pd[i][1]);
        b.v[2][i] = t2.process(b.i_pd[i][2]);
      }
      tia_[0] = t0;
      tia_[1] = t1;
      tia_[2] = t2;
    }
    for (int c = 0; c < kNumCarriers; ++c) {
      const size_t ch0 = static_cast<size_t>(channel_of(c, 0));
      Bandpass f0 = bp_[ch0], f1 = bp_[ch0 + 1], f2 = bp_[ch0 + 2];
      for (uint32_t i = 0; i < kBlock; ++i) {
        b.bp[ch0][i] = f0.process(b.v[0][i]);
        b.bp[ch0 + 1][i] = f1.process(b.v[1][i]);
        b.bp[ch0 + 2][i] = f2.process(b.v[2][i]);
      }
      bp_[ch0] = f0;
      bp_[ch0 + 1] = f1;
      bp_[ch0 + 2] = f2;
    }
    // Trace points of this block.
    const size_t trace0 = out.trace.size();
    if (p_.trace_decimation != 0) {
      for (uint32_t i = 0; i < kBlock; ++i) {
        if ((n0 + i) % p_.trace_decimation == 0) {
          PllTracePoint t{};
          t.sample = n0 + i;
          out.trace.push_back(t);
        }
      }
    }
    {
      static_assert(kNumCarriers == 2, "the PLL loop below interleaves two carriers");
      Pll q0 = pll_[0], q1 = pll_[1];
      PllOut o0{}, o1{};
      size_t t = trace0;
      for (uint32_t i = 0; i < kBlock; ++i) {
        o0 = q0.process(fx::sat32(static_cast<int64_t>(b.bp[0][i]) + b.bp[1][i] + b.bp[2][i]));
        o1 = q1.process(fx::sat32(static_cast<int64_t>(b.bp[3][i]) + b.bp[4][i] + b.bp[5][i]));
        b.ref_i[0][i] = o0.ref_i;
        b.ref_sin[0][i] = o0.ref_sin_q15;
        b.ref_i[1][i] = o1.ref_i;
        b.ref_sin[1][i] = o1.ref_sin_q15;
        if (t < out.trace.size() && out.trace[t].sample == n0 + i) {
          const PllOut* o[kNumCarriers] = {&o0, &o1};
          for (int c = 0; c < kNumCarriers; ++c) {
            out.trace[t].freq_word[c] = o[c]->freq_word;
            out.trace[t].lock_metric[c] = o[c]->lock_metric;
            out.trace[t].locked[c] = o[c]->locked;
          }
          ++t;
        }
      }
      pll_[0] = q0;
      pll_[1] = q1;
      const PllOut* o[kNumCarriers] = {&o0, &o1};
      for (int c = 0; c < kNumCarriers; ++c) {
        locked_[c] = o[c]->locked;
        word_[c] = o[c]->freq_word;
        metric_[c] = o[c]->lock_metric;
      }
    }
    // Lock-ins: the output stage runs only where the ADC samples (its sample-and-hold instants in
    // this block, in time order); every other sample only updates the low-pass.
    const uint32_t blk0 = static_cast<uint32_t>(n0 % kSamplesPerFrame);
    for (int ch = 0; ch < kNumChannels; ++ch) {
      const int c = ch / kNumPhotodiodes;
      Lockin li = lockin_[static_cast<size_t>(ch)];
      const int32_t* ref = b.ref_i[c];
      const int16_t* rs = b.ref_sin[c];
      uint32_t i = 0;
      for (const AdcSampleInstant& s : adc_.schedule().frame()) {
        if (s.channel != ch || s.sample < blk0 || s.sample >= blk0 + kBlock) continue;
        for (const uint32_t end = s.sample - blk0; i < end; ++i)
          li.update(b.bp[ch][i], ref[i], rs[i]);
        b.v_out[ch][i] = li.process(b.bp[ch][i], ref[i], rs[i]);
        ++i;
      }
      for (; i < kBlock; ++i) li.update(b.bp[ch][i], ref[i], rs[i]);
      lockin_[static_cast<size_t>(ch)] = li;
    }
    // The ADC converts each sample-and-hold instant's lock-in output.
    int32_t v_now[kNumChannels] = {};
    for (const AdcSampleInstant& s : adc_.schedule().frame()) {
      if (s.sample < blk0 || s.sample >= blk0 + kBlock) continue;
      const uint32_t i = s.sample - blk0;
      v_now[s.channel] = b.v_out[s.channel][i];
      const int ch = adc_.process(n0 + i, v_now);
      out.conversions.push_back(ChainConversion{static_cast<uint32_t>(n0 + i - frame_start), ch,
                                                adc_.code(ch), v_now[ch]});
    }
    n_ += kBlock;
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

void Chain::block_digests(uint64_t out[kChainBlocks]) const {
  Digest d[kChainBlocks];
  synth_.digest(d[0]);
  for (const auto& t : tia_) t.digest(d[1]);
  for (const auto& b : bp_) b.digest(d[2]);
  for (const auto& q : pll_) q.digest(d[3]);
  for (const auto& l : lockin_) l.digest(d[4]);
  adc_.digest(d[5]);
  for (int k = 0; k < kChainBlocks; ++k) out[k] = d[k].value();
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
