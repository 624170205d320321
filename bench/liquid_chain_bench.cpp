// A peer of BM_Chain written with liquid-dsp (Debian libliquid-dev) in float, so that the
// integer chain's speed is measured against a well-kept float DSP library on the same machine in
// the same run (docs/performance.md, "Against a float library"). The same topology and the same
// per-sample work as dsp/chain.cpp's Chain::run_frame, robot setup (5 and 11 kHz), fluorescent
// ballast:
//   synthesis   three photodiodes: the two LED carriers (square gates from liquid NCOs) times a
//               constant envelope, ambient with 100 Hz flicker (three harmonics) and the 40 kHz
//               ballast, Gaussian noise (liquid's randnf) per photodiode;
//   TIA         per photodiode, liquid iirfilt_rrrf: the 159 kHz pole and the 300 Hz AC coupling
//               (two first-order sections, bilinear), clipped to the rails;
//   band-pass   per photodiode and carrier (6), iirfilt_rrrf biquad, Q 5, gain 10, clipped;
//   PLL         per carrier, liquid nco_crcf with its PLL (nco_crcf_pll_step): hard-limited sum
//               of the carrier's three band-passes times the sign of the NCO's in-phase output
//               (an XOR phase detector), 100 Hz loop bandwidth;
//   lock-in     per channel (6): switching mixer on the sign of the NCO's in-phase output,
//               second-order Butterworth low-pass at 100 Hz (iirfilt_rrrf, second-order
//               sections), gain 50, clipped to 0..5 V, on every sample;
//   ADC         six conversions a 1 ms segment (60 a frame), 10 bits.
// Like dsp/chain.cpp it works on 1 ms segments (400 samples) stage by stage, with liquid's block
// calls (iirfilt_rrrf_execute_block) for the filters; the PLLs run sample by sample.
// What it does differently from dsp/: float arithmetic (24-bit mantissa: no bit-exact vectors,
// results depend on compiler and flags), no edge interpolation in the phase detector or the
// switching mixer (the sampled square aliases), liquid's complex-NCO PLL loop filter instead of
// the 4046-style PI loop with its ripple pole and lock detector, and one library call per block
// (no interleaving of the parallel channels' recursions, the lock-in output stage on
// every sample instead of at the ADC instants only). It is a speed reference only; nothing checks
// its outputs beyond being finite.
#include <benchmark/benchmark.h>
#include <liquid/liquid.h>

#include <cmath>
#include <cstdint>

namespace {

const float kFsHz = 400000.0f;
const int kSamplesPerFrame = 4000;
const int kPd = 3;
const int kCarriers = 2;
const float kCarrierHz[kCarriers] = {5000.0f, 11000.0f};
const float kTwoPi = 6.283185307179586f;
const float kFlickerAmp[3] = {0.05f, 0.02f, 0.01f};

// First-order bilinear sections, the TIA pole (low-pass) and the coupling (high-pass).
void first_order_lowpass(float fc, float* b, float* a) {
  const float k = std::tan(kTwoPi * fc / (2.0f * kFsHz));
  b[0] = k / (1.0f + k);
  b[1] = b[0];
  a[0] = 1.0f;
  a[1] = (k - 1.0f) / (1.0f + k);
}
void first_order_highpass(float fc, float* b, float* a) {
  const float k = std::tan(kTwoPi * fc / (2.0f * kFsHz));
  b[0] = 1.0f / (1.0f + k);
  b[1] = -b[0];
  a[0] = 1.0f;
  a[1] = (k - 1.0f) / (1.0f + k);
}

class LiquidChain {
 public:
  LiquidChain() {
    for (int c = 0; c < kCarriers; ++c) {
      led_[c] = nco_crcf_create(LIQUID_NCO);
      nco_crcf_set_frequency(led_[c], kTwoPi * kCarrierHz[c] / kFsHz);
      pll_[c] = nco_crcf_create(LIQUID_NCO);
      nco_crcf_set_frequency(pll_[c], kTwoPi * kCarrierHz[c] * 1.01f / kFsHz);
      nco_crcf_pll_set_bandwidth(pll_[c], kTwoPi * 100.0f / kFsHz);
    }
    for (int h = 0; h < 3; ++h) {  // 100 Hz flicker and its 2nd and 3rd harmonics
      flicker_[h] = nco_crcf_create(LIQUID_NCO);
      nco_crcf_set_frequency(flicker_[h], kTwoPi * 100.0f * static_cast<float>(h + 1) / kFsHz);
    }
    ballast_ = nco_crcf_create(LIQUID_NCO);
    nco_crcf_set_frequency(ballast_, kTwoPi * 40000.0f / kFsHz);
    float b[2];
    float a[2];
    for (int pd = 0; pd < kPd; ++pd) {
      first_order_lowpass(159000.0f, b, a);
      tia_[pd] = iirfilt_rrrf_create(b, 2, a, 2);
      first_order_highpass(300.0f, b, a);
      coupling_[pd] = iirfilt_rrrf_create(b, 2, a, 2);
      for (int c = 0; c < kCarriers; ++c) {
        // RBJ band-pass, constant peak gain, times the centre gain 10.
        const float w0 = kTwoPi * kCarrierHz[c] / kFsHz;
        const float alpha = std::sin(w0) / (2.0f * 5.0f);
        const float a0 = 1.0f + alpha;
        const float bb[3] = {10.0f * alpha / a0, 0.0f, -10.0f * alpha / a0};
        const float aa[3] = {1.0f, -2.0f * std::cos(w0) / a0, (1.0f - alpha) / a0};
        bp_[c][pd] = iirfilt_rrrf_create(const_cast<float*>(bb), 3, const_cast<float*>(aa), 3);
        lpf_[c][pd] =
            iirfilt_rrrf_create_prototype(LIQUID_IIRDES_BUTTER, LIQUID_IIRDES_LOWPASS,
                                          LIQUID_IIRDES_SOS, 2, 100.0f / kFsHz, 0.0f, 1.0f, 60.0f);
      }
    }
  }
  ~LiquidChain() {
    for (int c = 0; c < kCarriers; ++c) {
      nco_crcf_destroy(led_[c]);
      nco_crcf_destroy(pll_[c]);
      for (int pd = 0; pd < kPd; ++pd) {
        iirfilt_rrrf_destroy(bp_[c][pd]);
        iirfilt_rrrf_destroy(lpf_[c][pd]);
      }
    }
    for (int pd = 0; pd < kPd; ++pd) {
      iirfilt_rrrf_destroy(tia_[pd]);
      iirfilt_rrrf_destroy(coupling_[pd]);
    }
    for (int h = 0; h < 3; ++h) nco_crcf_destroy(flicker_[h]);
    nco_crcf_destroy(ballast_);
  }
  LiquidChain(const LiquidChain&) = delete;
  LiquidChain& operator=(const LiquidChain&) = delete;

  // One 10 ms frame in ten 1 ms segments of 400 samples, stage by stage as dsp/chain.cpp does
  // (liquid's block calls where the stage has no feedback from a later one); returns a sum of the
  // ADC codes (kept so nothing is optimised away).
  uint32_t run_frame() {
    uint32_t code_sum = 0;
    for (int seg = 0; seg < kSamplesPerFrame / kSeg; ++seg) {
      // Synthesis, picoamperes (the integer chain's benchmark point: 80, 90, 100 nA carriers on
      // 500 nA ambient, 10 % ballast depth, flicker with three harmonics), then volts.
      for (int n = 0; n < kSeg; ++n) {
        float gate[kCarriers];
        for (int c = 0; c < kCarriers; ++c) {
          gate[c] = nco_crcf_sin(led_[c]) >= 0.0f ? 1.0f : 0.0f;
          nco_crcf_step(led_[c]);
        }
        float flicker = 0.0f;
        for (int h = 0; h < 3; ++h) {
          flicker += kFlickerAmp[h] * nco_crcf_cos(flicker_[h]);
          nco_crcf_step(flicker_[h]);
        }
        const float ballast = 0.1f * nco_crcf_cos(ballast_);
        nco_crcf_step(ballast_);
        for (int pd = 0; pd < kPd; ++pd) {
          const float env = 80000.0f + 10000.0f * static_cast<float>(pd);
          const float i_pa = env * (gate[0] + gate[1]) + 500000.0f * (1.0f + flicker + ballast) +
                             400.0f * randnf();
          x_[pd][n] = i_pa * 1e-7f;  // 100 kOhm: V = I Rf
        }
      }
      // TIA and coupling, clipped; the band-passes, clipped.
      for (int pd = 0; pd < kPd; ++pd) {
        iirfilt_rrrf_execute_block(tia_[pd], x_[pd], kSeg, t_[pd]);
        clip_block(t_[pd], 2.4f);
        iirfilt_rrrf_execute_block(coupling_[pd], t_[pd], kSeg, x_[pd]);
        clip_block(x_[pd], 2.4f);
        for (int c = 0; c < kCarriers; ++c) {
          iirfilt_rrrf_execute_block(bp_[c][pd], x_[pd], kSeg, bp_out_[c][pd]);
          clip_block(bp_out_[c][pd], 2.4f);
        }
      }
      // The PLLs (per sample: the loop feeds back) and the switching mixers.
      for (int c = 0; c < kCarriers; ++c) {
        for (int n = 0; n < kSeg; ++n) {
          const float sum = bp_out_[c][0][n] + bp_out_[c][1][n] + bp_out_[c][2][n];
          const float in_sign = sum >= 0.0f ? 1.0f : -1.0f;
          const float ref_i = nco_crcf_cos(pll_[c]) >= 0.0f ? 1.0f : -1.0f;
          const float ref_q = nco_crcf_sin(pll_[c]) >= 0.0f ? 1.0f : -1.0f;
          nco_crcf_pll_step(pll_[c], 0.5f * in_sign * ref_q);  // XOR phase detector
          nco_crcf_step(pll_[c]);
          for (int pd = 0; pd < kPd; ++pd) bp_out_[c][pd][n] *= ref_i;
        }
        // The lock-in low-passes, gain and rails on every sample.
        for (int pd = 0; pd < kPd; ++pd) {
          float* y = t_[pd];
          iirfilt_rrrf_execute_block(lpf_[c][pd], bp_out_[c][pd], kSeg, y);
          for (int n = 0; n < kSeg; ++n)
            y[n] = std::fmin(std::fmax(50.0f * y[n] + 2.5f, 0.0f), 5.0f);
          out_[c * kPd + pd] = y[kSeg - 1];
        }
        // The ADC's six conversions of the segment, round-robin over the channels.
        for (int k = 0; k < 6; ++k) {
          const float v = t_[k % kPd][66 * k];
          code_sum += static_cast<uint32_t>(std::lround(v * (1023.0f / 5.0f)));
        }
      }
    }
    return code_sum;
  }

 private:
  static void clip_block(float* x, float rail) {
    for (int n = 0; n < kSeg; ++n) x[n] = std::fmin(std::fmax(x[n], -rail), rail);
  }
  static const int kSeg = 400;  // 1 ms

  float x_[kPd][kSeg] = {};
  float t_[kPd][kSeg] = {};
  float bp_out_[kCarriers][kPd][kSeg] = {};

  nco_crcf led_[kCarriers];
  nco_crcf pll_[kCarriers];
  nco_crcf flicker_[3];
  nco_crcf ballast_;
  iirfilt_rrrf tia_[kPd];
  iirfilt_rrrf coupling_[kPd];
  iirfilt_rrrf bp_[kCarriers][kPd];
  iirfilt_rrrf lpf_[kCarriers][kPd];
  float out_[kCarriers * kPd] = {};
};

void BM_LiquidChain(benchmark::State& state) {
  LiquidChain chain;
  for (auto _ : state) benchmark::DoNotOptimize(chain.run_frame());
  const double samples = double(state.iterations()) * kSamplesPerFrame;
  state.SetItemsProcessed(static_cast<int64_t>(samples));
  state.counters["x_realtime"] = benchmark::Counter(samples / kFsHz, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_LiquidChain)->Unit(benchmark::kMillisecond);

}  // namespace
