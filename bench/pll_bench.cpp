// Throughput of the bit-exact PLL (samples per second), per carrier and for the chain's pair.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "dsp/pll.hpp"
#include "dsp/units.hpp"

namespace {

// One 10 ms frame of a 0.1 V carrier at +1 % offset with a little deterministic dither.
std::vector<int32_t> frame(double f_hz) {
  std::vector<int32_t> x(hc::kSamplesPerFrame);
  for (size_t n = 0; n < x.size(); ++n) {
    const double t = static_cast<double>(n) / hc::kFs;
    x[n] = hc::q27_from_volts(0.1 * std::sin(2.0 * M_PI * f_hz * t) +
                              1e-3 * std::sin(7.1 * static_cast<double>(n)));
  }
  return x;
}

void BM_PllProcess(benchmark::State& state) {
  hc::PllParams p;
  p.carrier_hz = static_cast<double>(state.range(0));
  hc::Pll pll(p);
  const std::vector<int32_t> x = frame(p.carrier_hz * 1.01);
  for (auto _ : state) {
    for (int32_t v : x) {
      const hc::PllOut o = pll.process(v);
      benchmark::DoNotOptimize(o);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(x.size()));
}
BENCHMARK(BM_PllProcess)->Arg(5000)->Arg(11000)->Arg(17000);

// The chain runs two PLLs (one per carrier of the setup); items = input samples at 400 kHz, so
// items_per_second / 400000 is the real-time factor of the PLL stage.
void BM_PllPair11And17kHz(benchmark::State& state) {
  hc::PllParams p11, p17;
  p11.carrier_hz = 11000;
  p17.carrier_hz = 17000;
  hc::Pll a(p11), b(p17);
  const std::vector<int32_t> x11 = frame(11110), x17 = frame(17170);
  std::vector<int32_t> x(x11.size());
  for (size_t n = 0; n < x.size(); ++n) x[n] = x11[n] / 2 + x17[n] / 2;
  for (auto _ : state) {
    for (int32_t v : x) {
      const hc::PllOut oa = a.process(v);
      const hc::PllOut ob = b.process(v);
      benchmark::DoNotOptimize(oa);
      benchmark::DoNotOptimize(ob);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(x.size()));
}
BENCHMARK(BM_PllPair11And17kHz);

}  // namespace
