// Lock-in throughput: samples per second of one lock-in, and of the chain's six (3 photodiodes x
// 2 carriers) per 400 kHz sample. items_per_second / 400000 = the real-time factor.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "dsp/lockin.hpp"
#include "dsp/nco.hpp"
#include "dsp/prng.hpp"
#include "dsp/units.hpp"

namespace {

struct Input {
  std::vector<int32_t> v, sq;
  std::vector<int16_t> sn;
};

// 4000 samples (one frame): an 11 kHz carrier of 40 mV plus Gaussian noise, and its reference.
Input make_input() {
  Input in;
  hc::prng::Xoshiro256ss rng(1, 0);
  hc::nco::Nco ref(hc::nco::freq_word(11000000, hc::kFs), 0);
  for (uint32_t n = 0; n < hc::kSamplesPerFrame; ++n) {
    const uint32_t p = ref.step();
    const int64_t carrier = (int64_t{hc::nco::sin_q15(p)} * hc::q27_from_volts(0.040)) >> 15;
    const int64_t noise = rng.gauss_scaled(int64_t{1} << 30) >> 16;
    in.v.push_back(static_cast<int32_t>(carrier + noise));
    in.sq.push_back(hc::nco::square_i(p));
    in.sn.push_back(hc::nco::sin_q15(p));
  }
  return in;
}

void BM_Lockin(benchmark::State& state) {
  hc::LockinParams p;
  p.mixer = static_cast<hc::MixerKind>(state.range(0));
  hc::Lockin lk(p);
  const Input in = make_input();
  int64_t sum = 0;
  for (auto _ : state) {
    for (size_t i = 0; i < in.v.size(); ++i) sum += lk.process(in.v[i], in.sq[i], in.sn[i]);
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(in.v.size()));
}
BENCHMARK(BM_Lockin)
    ->ArgName("mixer")
    ->Arg(static_cast<int>(hc::MixerKind::Square))
    ->Arg(static_cast<int>(hc::MixerKind::SquareSampled))
    ->Arg(static_cast<int>(hc::MixerKind::Sine));

// Six lock-ins per input sample, as in the chain: items are 400 kHz sample instants.
void BM_LockinSixChannels(benchmark::State& state) {
  std::vector<hc::Lockin> lk(6, hc::Lockin(hc::LockinParams()));
  const Input in = make_input();
  int64_t sum = 0;
  for (auto _ : state) {
    for (size_t i = 0; i < in.v.size(); ++i) {
      for (auto& l : lk) sum += l.process(in.v[i], in.sq[i], in.sn[i]);
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(in.v.size()));
}
BENCHMARK(BM_LockinSixChannels);

}  // namespace
