// Throughput of the whole chain: three photodiodes x two carriers, both PLLs, the ADC, at kFs.
// `x_realtime` is simulated seconds per wall second on one core.
#include <benchmark/benchmark.h>

#include "dsp/chain.hpp"
#include "dsp/chain_ref.hpp"

namespace {

hc::SynthesisPoint constant_point(uint64_t) {
  hc::SynthesisPoint pt{};
  for (int pd = 0; pd < hc::kNumPhotodiodes; ++pd) {
    for (int c = 0; c < hc::kNumCarriers; ++c) pt.env[pd][c] = 80000 + 10000 * pd;
    pt.ambient[pd] = 500000;
  }
  return pt;
}

void BM_Chain(benchmark::State& state) {
  hc::ChainParams p = hc::ChainParams::robot();
  p.synth.ballast = hc::BallastParams::fluorescent();
  hc::Chain chain(p);
  hc::ChainFrame f;
  const hc::PointSource src = constant_point;
  for (auto _ : state) {
    chain.run_frame(src, f);
    benchmark::DoNotOptimize(f.state_digest);
  }
  const double samples = double(state.iterations()) * hc::kSamplesPerFrame;
  state.SetItemsProcessed(static_cast<int64_t>(samples));
  state.counters["x_realtime"] = benchmark::Counter(samples / hc::kFs, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Chain)->Unit(benchmark::kMillisecond);

void BM_ChainRef(benchmark::State& state) {
  hc::ChainParams p = hc::ChainParams::robot();
  p.synth.ballast = hc::BallastParams::fluorescent();
  hc::ChainRef chain(p);
  hc::ChainRefFrame f;
  const hc::PointSource src = constant_point;
  for (auto _ : state) {
    chain.run_frame(src, f);
    benchmark::DoNotOptimize(f.freq_hz[0]);
  }
  const double samples = double(state.iterations()) * hc::kSamplesPerFrame;
  state.SetItemsProcessed(static_cast<int64_t>(samples));
  state.counters["x_realtime"] = benchmark::Counter(samples / hc::kFs, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ChainRef)->Unit(benchmark::kMillisecond);

}  // namespace
