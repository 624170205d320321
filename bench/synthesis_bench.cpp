// Throughput of the stimulus synthesis (samples/s; one sample = three photodiode currents).
#include <benchmark/benchmark.h>

#include "dsp/synthesis.hpp"
#include "dsp/synthesis_ref.hpp"

namespace {

hc::SynthesisPoint bench_point() {
  hc::SynthesisPoint pt{};
  for (int pd = 0; pd < hc::kNumPhotodiodes; ++pd) {
    pt.env[pd][0] = 100000 + 1000 * pd;
    pt.env[pd][1] = 80000 + 700 * pd;
    pt.ambient[pd] = 2000000;
  }
  return pt;
}

// args: noise on/off, all three disturbers on/off (off = flicker only, the default), LEDs
// area-sampled.
void BM_Synthesis(benchmark::State& state) {
  hc::SynthesisParams p;
  p.noise.enabled = state.range(0) != 0;
  if (state.range(1) != 0) {
    p.ballast = hc::BallastParams::fluorescent();
    p.pwm = hc::PwmParams::led_lamp();
  }
  p.led[0].area_sampled = p.led[1].area_sampled = state.range(2) != 0;
  hc::Synthesis s(p);
  hc::SynthesisPoint pt = bench_point();
  int32_t out[hc::kSamplesPerEnvelope][hc::kNumPhotodiodes];
  for (auto _ : state) {
    while (s.needs_point()) {
      s.push(pt);
      pt.ambient[0] ^= 1024;  // a changing envelope
    }
    s.process_block(out, hc::kSamplesPerEnvelope);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * hc::kSamplesPerEnvelope);
}
BENCHMARK(BM_Synthesis)
    ->ArgNames({"noise", "all_disturbers", "area"})
    ->Args({0, 0, 0})
    ->Args({1, 0, 0})
    ->Args({1, 1, 0})
    ->Args({1, 1, 1});

void BM_SynthesisRef(benchmark::State& state) {
  hc::SynthesisParams p;
  p.ballast = hc::BallastParams::fluorescent();
  p.pwm = hc::PwmParams::led_lamp();
  hc::SynthesisRef s(p);
  const hc::SynthesisPoint pt = bench_point();
  double out[hc::kNumPhotodiodes];
  for (auto _ : state) {
    for (uint32_t j = 0; j < hc::kSamplesPerEnvelope; ++j) {
      while (s.needs_point()) s.push(pt);
      s.process(out);
      benchmark::DoNotOptimize(out);
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * hc::kSamplesPerEnvelope);
}
BENCHMARK(BM_SynthesisRef);

}  // namespace
