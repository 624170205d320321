// Throughput of the analog front end (samples per second): TIA, band-pass, and the chain's AFE
// share of 3 photodiodes x (1 TIA + 2 band-passes). items_per_second / 400000 is the real-time
// factor.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "dsp/bandpass.hpp"
#include "dsp/tia.hpp"
#include "dsp/units.hpp"

namespace {

const double kPi = 3.14159265358979323846;

// One 10 ms frame of photocurrent (pA): 2 uA ambient, 100 nA carriers at 11 and 17 kHz.
std::vector<int32_t> current_frame() {
  std::vector<int32_t> x(hc::kSamplesPerFrame);
  for (size_t n = 0; n < x.size(); ++n) {
    const double t = static_cast<double>(n) / hc::kFs;
    x[n] = static_cast<int32_t>(std::llround(2e6 + 1e5 * std::sin(2 * kPi * 11000.0 * t) +
                                             1e5 * std::sin(2 * kPi * 17000.0 * t)));
  }
  return x;
}

// The same frame after a TIA (Q27 volts).
std::vector<int32_t> voltage_frame() {
  hc::Tia tia(hc::TiaParams{});
  std::vector<int32_t> v;
  for (int32_t i : current_frame()) v.push_back(tia.process(i));
  return v;
}

void BM_TiaProcess(benchmark::State& state) {
  hc::Tia tia(hc::TiaParams{});
  const std::vector<int32_t> x = current_frame();
  for (auto _ : state) {
    for (int32_t i : x) benchmark::DoNotOptimize(tia.process(i));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(x.size()));
}
BENCHMARK(BM_TiaProcess);

void BM_BandpassProcess(benchmark::State& state) {
  hc::BandpassParams p;
  p.f0_hz = static_cast<double>(state.range(0));
  hc::Bandpass bp(p);
  const std::vector<int32_t> x = voltage_frame();
  for (auto _ : state) {
    for (int32_t v : x) benchmark::DoNotOptimize(bp.process(v));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(x.size()));
}
BENCHMARK(BM_BandpassProcess)->Arg(5000)->Arg(11000)->Arg(17000);

// The chain's front end: 3 photodiodes, each 1 TIA + band-passes at 11 and 17 kHz. Items are
// 400 kHz time steps (all 9 blocks advanced once).
void BM_AfeThreePhotodiodesTwoCarriers(benchmark::State& state) {
  std::vector<hc::Tia> tia(3, hc::Tia(hc::TiaParams{}));
  hc::BandpassParams p11, p17;
  p11.f0_hz = 11000.0;
  p17.f0_hz = 17000.0;
  std::vector<hc::Bandpass> bp11(3, hc::Bandpass(p11)), bp17(3, hc::Bandpass(p17));
  const std::vector<int32_t> x = current_frame();
  for (auto _ : state) {
    for (int32_t i : x) {
      for (size_t pd = 0; pd < 3; ++pd) {
        const int32_t v = tia[pd].process(i + static_cast<int32_t>(pd));
        benchmark::DoNotOptimize(bp11[pd].process(v));
        benchmark::DoNotOptimize(bp17[pd].process(v));
      }
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(x.size()));
}
BENCHMARK(BM_AfeThreePhotodiodesTwoCarriers);

}  // namespace
