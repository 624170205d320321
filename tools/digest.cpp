// `hypercube digest`: digests of the bit-exact chain's outputs on a fixed, fully disturbed input.
#include "dsp/digest.hpp"

#include <cstdio>
#include <string>

#include "dsp/chain.hpp"
#include "tools/demo.hpp"

namespace hc::tools {

std::string chain_digests(double duration_s) {
  std::string out;
  const ChainParams setups[2] = {ChainParams::xy_table(), ChainParams::robot()};
  const char* names[2] = {"xy_table", "robot"};
  for (int k = 0; k < 2; ++k) {
    ChainParams p = setups[k];
    p.synth.led[0].freq_mhz += 31000;  // LED oscillators off nominal
    p.synth.led[1].freq_mhz -= 47000;
    p.synth.flicker = FlickerParams::incandescent();
    p.synth.ballast = BallastParams::fluorescent();
    p.synth.pwm = PwmParams::led_lamp();
    p.synth.noise.seed = 0xC0FFEEu + static_cast<uint64_t>(k);
    p.adc.noise_lsb = 0.5;
    p.adc.seed = 99;
    Chain chain(p);
    // Envelopes that ramp and step, so every interpolation path runs.
    const PointSource src = [](uint64_t j) {
      SynthesisPoint pt{};
      for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
        for (int c = 0; c < kNumCarriers; ++c) {
          pt.env[pd][c] = static_cast<int32_t>(60000 + 15000 * pd + 20000 * c +
                                               static_cast<int64_t>((j * 37) % 400) * 50);
        }
        pt.ambient[pd] = static_cast<int32_t>(400000 + 100000 * static_cast<uint64_t>(pd) +
                                              ((j / 100) % 2) * 200000);
      }
      return pt;
    };
    Digest codes, state;
    ChainFrame f;
    const int frames = static_cast<int>(duration_s * 100.0 + 0.5);
    for (int i = 0; i < frames; ++i) {
      chain.run_frame(src, f);
      for (const ChainConversion& c : f.conversions) {
        codes.u32(c.sample);
        codes.i32(c.channel);
        codes.u32(c.code);
        codes.i32(c.v_q27);
      }
      for (int c = 0; c < kNumCarriers; ++c) {
        codes.u32(f.freq_word[c]);
        codes.i32(f.lock_metric[c]);
      }
    }
    chain.digest(state);
    char line[160];
    std::snprintf(line, sizeof line, "%s frames=%d outputs=%016llx state=%016llx\n", names[k],
                  frames, static_cast<unsigned long long>(codes.value()),
                  static_cast<unsigned long long>(state.value()));
    out += line;
  }
  return out;
}

}  // namespace hc::tools
