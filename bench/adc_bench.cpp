// Throughput of the ADC block: conversions per second (items_per_second).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "dsp/adc.hpp"
#include "dsp/adc_ref.hpp"

namespace {

std::vector<int32_t> Ramp() {
  std::vector<int32_t> v(4096);
  for (size_t i = 0; i < v.size(); ++i) v[i] = static_cast<int32_t>(i * 163840u);  // 0..5 V
  return v;
}

void BM_AdcConvertIdeal(benchmark::State& state) {
  hc::Adc adc(hc::AdcParams{});
  const std::vector<int32_t> v = Ramp();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(adc.convert(v[i]));
    i = (i + 1) & 4095u;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AdcConvertIdeal);

void BM_AdcConvertDatasheetPreset(benchmark::State& state) {
  hc::Adc adc(hc::adc_datasheet_typical(1));  // table + offset + gain + 0.5 LSB noise
  const std::vector<int32_t> v = Ramp();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(adc.convert(v[i]));
    i = (i + 1) & 4095u;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AdcConvertDatasheetPreset);

// The sampler as the chain uses it: called every sample at kFs with six channel voltages, a
// conversion every 50 samples in 6 of 8 slots. Items = simulated samples.
void BM_AdcSamplerPerSample(benchmark::State& state) {
  hc::AdcSampler s(hc::adc_datasheet_typical(1), hc::AdcScheduleParams{});
  int32_t v[6] = {100000000, 200000000, 300000000, 400000000, 500000000, 600000000};
  uint64_t n = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(s.process(n, v));
    ++n;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AdcSamplerPerSample);

void BM_AdcRefConvertNoisy(benchmark::State& state) {
  hc::AdcRef ref(hc::adc_datasheet_typical(1));
  double v = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ref.convert(v));
    v = v > 5.0 ? 0.0 : v + 0.001;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AdcRefConvertNoisy);

}  // namespace
