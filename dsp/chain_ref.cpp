#include "dsp/chain_ref.hpp"

#include <cmath>

namespace hc {

ChainRef::ChainRef(const ChainParams& p)
    : p_(resolved(p)), synth_(p_.synth), adc_(p_.adc), schedule_(p_.schedule) {
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) tia_.emplace_back(p_.tia);
  for (int c = 0; c < kNumCarriers; ++c) {
    PllParams q = p_.pll;
    q.carrier_hz = p_.nominal_hz[c];
    pll_.emplace_back(q);
    BandpassParams b = p_.bandpass;
    b.f0_hz = p_.nominal_hz[c];
    for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
      bp_.emplace_back(b);
      lockin_.emplace_back(p_.lockin);
    }
  }
}

void ChainRef::run_frame(const PointSource& src, ChainRefFrame& out) {
  out.index = frames_;
  out.conversions.clear();
  double i_pd[kNumPhotodiodes];
  double bp[kNumChannels];
  double v_out[kNumChannels];
  const uint64_t frame_start = n_;
  for (uint32_t s = 0; s < kSamplesPerFrame; ++s, ++n_) {
    while (synth_.needs_point()) synth_.push(src(next_point_++));
    synth_.process(i_pd);
    for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
      const double v = tia_[static_cast<size_t>(pd)].process(i_pd[pd]);
      for (int c = 0; c < kNumCarriers; ++c) {
        const int ch = channel_of(c, pd);
        bp[ch] = bp_[static_cast<size_t>(ch)].process(v);
      }
    }
    for (int c = 0; c < kNumCarriers; ++c) {
      const int b = channel_of(c, 0);
      const PllRefOut o = pll_[static_cast<size_t>(c)].process(bp[b] + bp[b + 1] + bp[b + 2]);
      const int32_t ref_square = o.ref_i < 0 ? -1 : 1;
      const int16_t ref_sin = static_cast<int16_t>(std::lround(o.ref_sin * 32767.0));
      for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
        v_out[b + pd] =
            lockin_[static_cast<size_t>(b + pd)].process(bp[b + pd], ref_square, ref_sin);
      }
      out.locked[c] = o.locked;
      out.freq_hz[c] = o.freq_hz;
    }
    const int ch = schedule_.channel_at(n_);
    if (ch != kAdcIdle) {
      out.conversions.push_back(ChainRefConversion{static_cast<uint32_t>(n_ - frame_start), ch,
                                                   adc_.convert(v_out[ch]), v_out[ch]});
    }
  }
  ++frames_;
}

}  // namespace hc
