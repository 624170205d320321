#include "dsp/synthesis.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsp/synthesis_ref.hpp"

using hc::kFs;
using hc::kSamplesPerEnvelope;
using hc::Synthesis;
using hc::SynthesisParams;
using hc::SynthesisPoint;
using hc::SynthesisRef;

namespace {

// Noise and disturbers off, no dark current: the output is the deterministic signal alone.
SynthesisParams quiet() {
  SynthesisParams p;
  p.dark_pa = 0;
  p.flicker = hc::FlickerParams::off();
  p.noise.enabled = false;
  return p;
}

SynthesisPoint point(int32_t env, int32_t amb) {
  SynthesisPoint pt{};
  for (int pd = 0; pd < 3; ++pd) {
    pt.env[pd][0] = env;
    pt.env[pd][1] = env;
    pt.ambient[pd] = amb;
  }
  return pt;
}

SynthesisPoint ambient_point(int32_t amb) {
  return point(0, amb);
}

// Runs n samples of photodiode pd with a constant point.
std::vector<int32_t> run_constant(Synthesis& s, const SynthesisPoint& pt, size_t n, int pd = 0) {
  std::vector<int32_t> out(n);
  int32_t i[3];
  for (size_t j = 0; j < n; ++j) {
    while (s.needs_point()) s.push(pt);
    s.process(i);
    out[j] = i[pd];
  }
  return out;
}

// Amplitude of the complex exponential at f_hz in x (fs = kFs): 2 |sum x e^-jwn| / N.
double tone_amplitude(const std::vector<int32_t>& x, double f_hz) {
  std::complex<double> acc = 0;
  const double w = 2.0 * M_PI * f_hz / kFs;
  for (size_t n = 0; n < x.size(); ++n) acc += double(x[n]) * std::polar(1.0, -w * double(n));
  return 2.0 * std::abs(acc) / double(x.size());
}

// sum_{i=0}^{n-1} floor((a i + b) / m), the classic Euclid-like recursion (all values < 2^63).
uint64_t floor_sum(uint64_t n, uint64_t m, uint64_t a, uint64_t b) {
  uint64_t ans = 0;
  while (true) {
    if (a >= m) {
      ans += n * (n - 1) / 2 * (a / m);
      a %= m;
    }
    if (b >= m) {
      ans += n * (b / m);
      b %= m;
    }
    const uint64_t y_max = a * n + b;
    if (y_max < m) break;
    n = y_max / m;
    b = y_max % m;
    std::swap(m, a);
  }
  return ans;
}

// Number of n in [0, N) with (p0 + n w) mod 2^32 < thr, from [frac(x) < t] = floor(x) -
// floor(x - t): an independent closed form of the accumulator's on-count.
uint64_t predicted_on_count(uint64_t N, uint32_t w, uint32_t p0, uint32_t thr) {
  const uint64_t M = uint64_t{1} << 32;
  return floor_sum(N, M, w, p0) - floor_sum(N, M, w, p0 + M - thr) + N;
}

// Exact interpolation formula of the header: a + floor(((b - a) m + 200) / 400).
int64_t interp(int64_t a, int64_t b, int64_t m) {
  const int64_t num = (b - a) * m + 200;
  int64_t q = num / 400;
  if (num % 400 != 0 && num < 0) --q;
  return a + q;
}

}  // namespace

TEST(SynthesisTest, EnvelopeInterpolationIsExactAtPointsAndMidpoints) {
  Synthesis s(quiet());
  // Ambient only (LEDs dark): i = ambient(n). Points chosen to exercise rounding both ways.
  const int32_t pts[] = {1000, 2001, 0, 500000000, 499999999, 7};
  size_t next = 0;
  int32_t i[3];
  std::vector<int32_t> out;
  while (next < 2) s.push(ambient_point(pts[next++]));
  for (size_t seg = 0; seg + 1 < sizeof(pts) / sizeof(pts[0]); ++seg) {
    for (uint32_t m = 0; m < kSamplesPerEnvelope; ++m) {
      s.process(i);
      out.push_back(i[0]);
      ASSERT_EQ(i[0], interp(pts[seg], pts[seg + 1], m)) << "segment " << seg << " m " << m;
      EXPECT_EQ(i[1], i[0]);
      EXPECT_EQ(i[2], i[0]);
    }
    EXPECT_TRUE(s.needs_point());
    if (next < sizeof(pts) / sizeof(pts[0])) s.push(ambient_point(pts[next++]));
  }
  // At every point (m = 0) the output is the point itself; at midpoints the half-up rounding.
  EXPECT_EQ(out[0], 1000);
  EXPECT_EQ(out[200], 1501);  // 1000 + 500.5 -> 1501
  EXPECT_EQ(out[400], 2001);
  EXPECT_EQ(out[600], 1001);  // 2001 - 1000.5 -> 1000.5 rounds up to 1001
  EXPECT_EQ(out[800], 0);
  EXPECT_EQ(out[1000], 250000000);
  EXPECT_EQ(out[1200], 500000000);
  EXPECT_EQ(out[1400], 500000000);  // 500000000 - 0.5 rounds half up
  EXPECT_EQ(out[1600], 499999999);
  EXPECT_EQ(out[1800], 250000003);  // 499999999 - 249999996 = 250000003
}

TEST(SynthesisTest, LedEnvelopesAreInterpolatedAndGatedByTheSquare) {
  SynthesisParams p = quiet();
  p.led[0].freq_mhz = 12500000;  // 12.5 kHz: word 2^27, 16 samples on, 16 off
  p.led[1].freq_mhz = 12500000;
  p.led[1].phase0 = 0x80000000u;  // the other half-period
  Synthesis s(p);
  SynthesisPoint a{}, b{};
  a.env[1][0] = 1000;
  b.env[1][0] = 3000;
  a.env[1][1] = 40;
  b.env[1][1] = 40;
  s.push(a);
  s.push(b);
  int32_t i[3];
  for (uint32_t m = 0; m < kSamplesPerEnvelope; ++m) {
    s.process(i);
    const bool on0 = (m % 32) < 16;
    EXPECT_EQ(i[1], on0 ? interp(1000, 3000, m) : 40) << m;
    EXPECT_EQ(i[0], 0);
  }
}

TEST(SynthesisTest, SquareWaveOnCountOverOneSecondEqualsClosedFormPrediction) {
  SynthesisParams p = quiet();
  p.led[0].freq_mhz = 11000000;
  p.led[0].phase0 = 123456789u;
  p.led[1].freq_mhz = 17000000;
  p.led[1].duty_threshold = 1288490189u;  // round(0.3 * 2^32): 30 % duty
  p.led[1].phase0 = 0xF0000000u;
  Synthesis s(p);
  SynthesisPoint pt{};
  pt.env[0][0] = 1;  // photodiode 0 sees LED 0 only, photodiode 1 LED 1 only
  pt.env[1][1] = 1;
  const uint64_t N = kFs;  // 1 s
  uint64_t on[2] = {0, 0}, rising[2] = {0, 0};
  int32_t prev[2] = {0, 0}, i[3];
  for (uint64_t n = 0; n < N; ++n) {
    while (s.needs_point()) s.push(pt);
    s.process(i);
    for (int k = 0; k < 2; ++k) {
      on[k] += uint64_t(i[k]);
      if (n > 0 && i[k] == 1 && prev[k] == 0) ++rising[k];
      prev[k] = i[k];
    }
  }
  const auto& c = s.coeffs();
  EXPECT_EQ(on[0], predicted_on_count(N, c.led_word[0], p.led[0].phase0, 0x80000000u));
  EXPECT_EQ(on[1], predicted_on_count(N, c.led_word[1], p.led[1].phase0, 1288490189u));
  // Rising edges = accumulator wraps between sample 0 and sample N-1.
  for (int k = 0; k < 2; ++k) {
    const uint64_t wraps = (uint64_t(p.led[k].phase0) + (N - 1) * c.led_word[k]) >> 32;
    EXPECT_EQ(rising[k], wraps) << k;
  }
  EXPECT_EQ(rising[0], 11000u);  // 11 kHz for 1 s
  EXPECT_EQ(rising[1], 17000u);
  // Duty: 50 % and 30 % to within one sample per second.
  EXPECT_NEAR(double(on[0]), 200000.0, 1.0);
  EXPECT_NEAR(double(on[1]), 120000.0, 1.0);
}

TEST(SynthesisTest, LedCurrentSpectrumHasOddHarmonicsAtOneOverN) {
  SynthesisParams p = quiet();
  Synthesis s(p);
  SynthesisPoint pt{};
  pt.env[0][0] = 1000000;                                    // 1 uA peak, 11 kHz
  const std::vector<int32_t> x = run_constant(s, pt, 4000);  // 10 ms = 110 periods
  const double fund = tone_amplitude(x, 11000);
  // Continuous-time square 0..I: fundamental (2/pi) I. The sampled square differs by its
  // aliases (largest ones back on 11 kHz at -52 dBc): 0.1 % allowed.
  EXPECT_NEAR(fund, 2.0 / M_PI * 1e6, 0.001 * 2.0 / M_PI * 1e6);
  for (int n = 3; n <= 7; n += 2) {
    // Aliases onto the n-th harmonic are >= 35 dB below it (-52 dBc vs -20 log n): 3 % allowed.
    EXPECT_NEAR(tone_amplitude(x, 11000.0 * n) / fund, 1.0 / n, 0.03 / n) << n;
  }
  for (int n = 2; n <= 6; n += 2) {
    // A 50 % square has no even harmonics; only aliases and edge jitter remain (< -40 dBc).
    EXPECT_LT(tone_amplitude(x, 11000.0 * n) / fund, 0.01) << n;
  }
}

TEST(SynthesisTest, NaiveSquareAliasesOfOneCarrierLandOnTheOther) {
  // Documented artifact (docs/dsp/synthesis.md): with integer-kHz carriers every alias of the
  // sampled square lies on the 1 kHz grid, and some land exactly on the other carrier.
  SynthesisParams p = quiet();
  p.led[0].phase0 = 0x10000000u;  // edges between samples (a sample exactly on an edge of
  p.led[1].phase0 = 0x10000000u;  // the 17 kHz square, as with phase0 = 0, moves it to -44 dBc)
  Synthesis s(p);
  SynthesisPoint pt{};
  pt.env[0][0] = 1000000;  // photodiode 0: 11 kHz LED only
  pt.env[1][1] = 1000000;  // photodiode 1: 17 kHz LED only
  std::vector<int32_t> x0(4000), x1(4000);
  int32_t i[3];
  for (size_t n = 0; n < x0.size(); ++n) {
    while (s.needs_point()) s.push(pt);
    s.process(i);
    x0[n] = i[0];
    x1[n] = i[1];
  }
  const double db_11_on_17 = 20 * std::log10(tone_amplitude(x0, 17000) / tone_amplitude(x0, 11000));
  const double db_17_on_11 = 20 * std::log10(tone_amplitude(x1, 11000) / tone_amplitude(x1, 17000));
  // Levels of the coherent sum of aliases (harmonics 147, 253, ... of 11 kHz; 117, 283, ... of
  // 17 kHz), from a DFT of the ideal sampled squares (docs/dsp/synthesis.md): -41.3, -40.1 dBc.
  EXPECT_NEAR(db_11_on_17, -41.3, 0.3);
  EXPECT_NEAR(db_17_on_11, -40.1, 0.3);
}

namespace {

// Cross-carrier alias levels (dBc) of 11 -> 17 kHz and 17 -> 11 kHz, photodiodes 0 and 1.
void cross_levels(const SynthesisParams& p, double* db_11_on_17, double* db_17_on_11,
                  double* fund11 = nullptr) {
  Synthesis s(p);
  SynthesisPoint pt{};
  pt.env[0][0] = 1000000;
  pt.env[1][1] = 1000000;
  std::vector<int32_t> x0(4000), x1(4000);
  int32_t i[3];
  for (size_t n = 0; n < x0.size(); ++n) {
    while (s.needs_point()) s.push(pt);
    s.process(i);
    x0[n] = i[0];
    x1[n] = i[1];
  }
  *db_11_on_17 = 20 * std::log10(tone_amplitude(x0, 17000) / tone_amplitude(x0, 11000));
  *db_17_on_11 = 20 * std::log10(tone_amplitude(x1, 11000) / tone_amplitude(x1, 17000));
  if (fund11) *fund11 = tone_amplitude(x0, 11000);
}

}  // namespace

TEST(SynthesisTest, AreaSampledSquareDropsCrossCarrierAliasesBelowMinus70dBc) {
  SynthesisParams p = quiet();
  for (int k = 0; k < 2; ++k) {
    p.led[k].phase0 = 0x10000000u;
    p.led[k].area_sampled = true;
  }
  double a, b, fund;
  cross_levels(p, &a, &b, &fund);
  std::printf("[ figure   ] area-sampled crosstalk: 11->17 kHz %.1f dBc, 17->11 kHz %.1f dBc\n", a,
              b);
  // The one-sample box filter has zeros at multiples of fs, where the aliases come from:
  // |sinc| ~ 0.04 / k there, ~40 dB below the naive -41 dBc.
  EXPECT_LT(a, -70.0);
  EXPECT_LT(b, -70.0);
  // Fundamental: (2/pi) I times the box filter's sinc(f/fs) (-0.011 dB at 11 kHz); the residual
  // aliases onto 11 kHz are below -80 dBc: 0.01 % allowed.
  const double x = M_PI * 11000.0 / kFs;
  const double want = 2.0 / M_PI * 1e6 * std::sin(x) / x;
  EXPECT_NEAR(fund, want, 1e-4 * want);
}

TEST(SynthesisTest, AreaSampledOnFractionsIntegrateToTheDuty) {
  SynthesisParams p = quiet();
  p.led[0].area_sampled = true;
  p.led[0].duty_threshold = 1288490189u;  // 30 %
  Synthesis s(p);
  SynthesisPoint pt{};
  pt.env[0][0] = 1000000;
  int64_t sum = 0;
  int32_t i[3];
  for (uint32_t n = 0; n < kFs; ++n) {
    while (s.needs_point()) s.push(pt);
    s.process(i);
    ASSERT_GE(i[0], 0);
    ASSERT_LE(i[0], 1000000);
    sum += i[0];
  }
  // The sample intervals tile the phase circle: 1 s spans 11000 turns (+ 0.0012 sample), each
  // contributing thr / w samples of full current. Rounding: 0.5 pA per edge sample (22000 of
  // them) = 0.011 sample: 0.02 sample allowed.
  const double want = 11000.0 * 1288490189.0 / s.coeffs().led_word[0];
  EXPECT_NEAR(double(sum) / 1e6, want, 0.02);
  // Spot values: a sample entirely inside the on or off part is 1 or 0; an edge sample in between.
  EXPECT_EQ(hc::led_area_fraction_q30(0x10000000u, 0x01000000u, 0x80000000u), 1 << 30);
  EXPECT_EQ(hc::led_area_fraction_q30(0x90000000u, 0x01000000u, 0x80000000u), 0);
  EXPECT_EQ(hc::led_area_fraction_q30(0x80000000u, 0x01000000u, 0x80000000u), 1 << 29);
  EXPECT_EQ(hc::led_area_fraction_q30(0x00000000u, 0x01000000u, 0x80000000u), 1 << 29);  // wrap
  EXPECT_EQ(hc::led_area_fraction_q30(0x80400000u, 0x01000000u, 0x80000000u), 1 << 28);
}

TEST(SynthesisTest, FlickerAt100HzHasItsHarmonicsAtTheStatedLevels) {
  SynthesisParams p = quiet();
  p.flicker = hc::FlickerParams::incandescent();  // 10 %, harmonics 1, 0.1, 0.03
  Synthesis s(p);
  const double amb = 1e6;                                                       // 1 uA
  const std::vector<int32_t> x = run_constant(s, ambient_point(1000000), kFs);  // 1 s, 100 cycles
  // Expected amplitudes amb * depth * a_h. Sine table error (<= 2.2 LSB of 32768) and roundings
  // keep the error below 1e-4 relative: 0.1 % of the fundamental allowed.
  const double tol = 1e-3 * amb * 0.1;
  EXPECT_NEAR(tone_amplitude(x, 100), amb * 3277 / 32768.0, tol);
  EXPECT_NEAR(tone_amplitude(x, 200), amb * 3277 / 32768.0 * 3277 / 32768.0, tol);
  EXPECT_NEAR(tone_amplitude(x, 300), amb * 3277 / 32768.0 * 983 / 32768.0, tol);
  EXPECT_LT(tone_amplitude(x, 400), tol);  // no 4th harmonic configured
  // Zero-mean modulation: the DC stays the ambient DC (to 1 pA: rounding averages out).
  double mean = 0;
  for (int32_t v : x) mean += v;
  EXPECT_NEAR(mean / double(x.size()), amb, 1.0);
}

TEST(SynthesisTest, BallastToneAt40kHzHasItsDepth) {
  SynthesisParams p = quiet();
  p.ballast = hc::BallastParams::fluorescent();  // 40 kHz, 10 %
  Synthesis s(p);
  const std::vector<int32_t> x = run_constant(s, ambient_point(2000000), 4000);
  // 2 uA * 3277 / 32768; table error as above (1e-4 relative), 0.1 % allowed.
  const double expect = 2e6 * 3277 / 32768.0;
  EXPECT_NEAR(tone_amplitude(x, 40000), expect, 1e-3 * expect);
  EXPECT_LT(tone_amplitude(x, 80000), 1e-3 * expect);
}

TEST(SynthesisTest, LedLampPwmSwitchesTheAmbientBetweenExactLevels) {
  SynthesisParams p = quiet();
  p.pwm = hc::PwmParams::led_lamp();   // 1 kHz, depth 0.5
  p.pwm.duty_threshold = 0x40000000u;  // 25 % duty
  p.pwm.freq_mhz = 12500000;           // 32-sample period: 8 on, 24 off
  Synthesis s(p);
  // on = amb (1 + 2 d (1 - D)) = 1.75 amb, off = amb (1 - 2 d D) = 0.75 amb: zero-mean swing.
  const std::vector<int32_t> x = run_constant(s, ambient_point(1000000), 3200);
  int64_t sum = 0;
  for (size_t n = 0; n < x.size(); ++n) {
    ASSERT_EQ(x[n], (n % 32) < 8 ? 1750000 : 750000) << n;
    sum += x[n];
  }
  EXPECT_EQ(sum, int64_t{1000000} * 3200);
}

TEST(SynthesisTest, NoiseConstantsMatchTheShotNoiseFormula) {
  SynthesisParams p;
  Synthesis s(p);
  // round(q * fs * 1e12 * 2^32) with q = 1.602176634e-19 C, fs = 400 kHz.
  EXPECT_EQ(s.coeffs().k_shot_q32, 275251850);
  // 4kT/Rf (300 K, 100 kOhm) + (0.15 pA/rtHz)^2 = 0.18818 pA^2/Hz, times fs/2, in Q32.
  EXPECT_EQ(s.coeffs().floor_q32, 161643568086123);
  p.noise.temperature_k = 0;
  p.noise.amp_floor_pa_rthz = 0;
  Synthesis shot_only(p);
  // I = 67 nA: sqrt(q I fs) = 65.527 pA; isqrt floors the Q16 value (error < 2^-16 pA).
  EXPECT_NEAR(double(shot_only.sigma_q16_for(67000)) / 65536.0, 65.527, 0.001);
  SynthesisRef ref(SynthesisParams{});
  for (int64_t i : {0, 2000, 67000, 5000000, 1000000000}) {
    const double want = ref.sigma_pa(double(i));
    EXPECT_NEAR(double(s.sigma_q16_for(i)) / 65536.0, want, 1e-4 * want) << i;  // constants to 1e-8
  }
}

namespace {

// Sample sigma of (noisy - noiseless) over all three photodiodes.
double measured_sigma(const SynthesisParams& p, int32_t amb_pa, size_t n) {
  SynthesisParams q = p;
  q.noise.enabled = false;
  Synthesis noisy(p), clean(q);
  const SynthesisPoint pt = ambient_point(amb_pa);
  double sum = 0, sum2 = 0;
  int32_t a[3], b[3];
  for (size_t j = 0; j < n; ++j) {
    while (noisy.needs_point()) noisy.push(pt);
    while (clean.needs_point()) clean.push(pt);
    noisy.process(a);
    clean.process(b);
    for (int pd = 0; pd < 3; ++pd) {
      const double d = double(a[pd]) - double(b[pd]);
      sum += d;
      sum2 += d * d;
    }
  }
  const double m = sum / double(3 * n);
  return std::sqrt(sum2 / double(3 * n) - m * m);
}

}  // namespace

TEST(SynthesisTest, ShotNoiseSigmaMatchesSqrtQIFsWithin1PercentAtTwoCurrents) {
  SynthesisParams p = quiet();
  p.noise.enabled = true;
  p.noise.seed = 77;
  p.noise.temperature_k = 0;  // shot noise alone
  p.noise.amp_floor_pa_rthz = 0;
  // 3 x 400000 samples: the standard error of a sample sigma is sigma sqrt((kurt - 1) / 4N)
  // = 0.06 % for Irwin-Hall(4) (kurtosis 2.7), so a 1 % bound is > 15 standard errors.
  const size_t n = 400000;
  for (int32_t i_pa : {67000, 5000000}) {
    const double want = std::sqrt(1.602176634e-19 * i_pa * 1e-12 * kFs) * 1e12;
    const double got = measured_sigma(p, i_pa, n);
    std::printf("[ figure   ] shot noise at %d pA: sigma %.3f pA, sqrt(q I fs) %.3f pA\n", i_pa,
                got, want);
    EXPECT_NEAR(got, want, 0.01 * want) << i_pa;
  }
}

TEST(SynthesisTest, NoiseFloorAddsTheTiaThermalAndAmplifierNoise) {
  SynthesisParams p = quiet();
  p.noise.enabled = true;
  // Dark: sqrt((4kT/Rf + 0.15^2 pA^2/Hz) * fs / 2) = 194.0 pA. Statistical bound as above.
  const double got = measured_sigma(p, 0, 200000);
  std::printf("[ figure   ] dark noise floor: sigma %.3f pA (expected 194.0 pA)\n", got);
  EXPECT_NEAR(got, 194.0, 0.01 * 194.0);
}

TEST(SynthesisTest, ShotNoiseFollowsTheInstantaneousLedState) {
  SynthesisParams p = quiet();
  p.noise.enabled = true;
  p.noise.temperature_k = 0;
  p.noise.amp_floor_pa_rthz = 0;
  p.dark_pa = 2000;
  SynthesisParams q = p;
  q.noise.enabled = false;
  Synthesis noisy(p), clean(q);
  SynthesisPoint pt{};
  for (int pd = 0; pd < 3; ++pd) pt.env[pd][0] = 1000000;  // 1 uA while LED 0 is on
  double s2[2] = {0, 0};
  double cnt[2] = {0, 0};
  int32_t a[3], b[3];
  for (int j = 0; j < 200000; ++j) {
    while (noisy.needs_point()) noisy.push(pt);
    while (clean.needs_point()) clean.push(pt);
    noisy.process(a);
    clean.process(b);
    const int on = b[0] > 500000 ? 1 : 0;
    for (int pd = 0; pd < 3; ++pd) {
      const double d = double(a[pd]) - double(b[pd]);
      s2[on] += d * d;
      cnt[on] += 1;
    }
  }
  // On: sqrt(q * 1.002 uA * fs) = 253.4 pA; off (dark only): sqrt(q * 2 nA * fs) = 11.3 pA.
  // 3e5 samples each: 1 % is > 10 standard errors. The dark sigma is ~11 LSB, so the output's
  // integer rounding (variance 1/12 pA^2) adds 0.03 %.
  const double won = std::sqrt(1.602176634e-19 * 1002000e-12 * kFs) * 1e12;
  const double woff = std::sqrt(1.602176634e-19 * 2000e-12 * kFs) * 1e12;
  EXPECT_NEAR(std::sqrt(s2[1] / cnt[1]), won, 0.01 * won);
  EXPECT_NEAR(std::sqrt(s2[0] / cnt[0]), woff, 0.01 * woff);
}

namespace {

uint64_t run_digest(const SynthesisParams& p, size_t n, std::vector<int32_t>* out = nullptr) {
  Synthesis s(p);
  SynthesisPoint pt = point(300000, 2000000);
  int32_t i[3];
  for (size_t j = 0; j < n; ++j) {
    while (s.needs_point()) {
      s.push(pt);
      pt.env[0][0] += 1000;  // a changing stimulus
      pt.ambient[2] += 3000;
    }
    s.process(i);
    if (out)
      for (int pd = 0; pd < 3; ++pd) out->push_back(i[pd]);
  }
  hc::Digest d;
  s.digest(d);
  return d.value();
}

}  // namespace

TEST(SynthesisTest, SameSeedGivesSameDigestDifferentSeedDiffers) {
  SynthesisParams p;
  p.ballast = hc::BallastParams::fluorescent();
  p.noise.seed = 5;
  std::vector<int32_t> o1, o2, o3;
  const uint64_t d1 = run_digest(p, 12345, &o1);
  const uint64_t d2 = run_digest(p, 12345, &o2);
  p.noise.seed = 6;
  const uint64_t d3 = run_digest(p, 12345, &o3);
  EXPECT_EQ(d1, d2);
  EXPECT_EQ(o1, o2);
  EXPECT_NE(d1, d3);
  EXPECT_NE(o1, o3);
  EXPECT_NE(run_digest(p, 12346), d3);  // the digest moves with every sample
}

TEST(SynthesisTest, DisabledNoiseIsSeedIndependentZero) {
  SynthesisParams p = quiet();
  p.flicker = hc::FlickerParams::incandescent();
  std::vector<int32_t> o1, o2;
  p.noise.seed = 1;
  const uint64_t d1 = run_digest(p, 5000, &o1);
  p.noise.seed = 999;
  const uint64_t d2 = run_digest(p, 5000, &o2);
  EXPECT_EQ(o1, o2);
  EXPECT_EQ(d1, d2);
}

TEST(SynthesisTest, ResetRestoresTheStateAfterConstruction) {
  SynthesisParams p;
  Synthesis s(p);
  hc::Digest d0;
  s.digest(d0);
  const SynthesisPoint pt = point(1000, 1000);
  int32_t first[3], again[3];
  s.push(pt);
  s.push(pt);
  s.process(first);
  for (int j = 0; j < 999; ++j) {
    while (s.needs_point()) s.push(pt);
    s.process(again);
  }
  s.reset();
  hc::Digest d1;
  s.digest(d1);
  EXPECT_EQ(d0.value(), d1.value());
  s.push(pt);
  s.push(pt);
  s.process(again);
  for (int pd = 0; pd < 3; ++pd) EXPECT_EQ(first[pd], again[pd]);
}

TEST(SynthesisTest, AgreesWithDoubleTwinWithinStatedBoundNoiseOff) {
  SynthesisParams p = quiet();
  p.dark_pa = 2000;
  p.flicker = hc::FlickerParams::incandescent();
  p.flicker.phase0 = 0x12345678u;
  p.ballast = hc::BallastParams::fluorescent();
  p.pwm = hc::PwmParams::led_lamp();
  p.pwm.depth_q15 = 8192;  // total peak modulation 0.113 + 0.1 + 0.25 < 1
  p.pwm.duty_threshold = 0x60000000u;
  p.led[0].phase0 = 0x40000000u;
  p.led[1].duty_threshold = 0x70000000u;
  p.led[1].area_sampled = true;
  Synthesis s(p);
  SynthesisRef r(p);
  // Bound: interpolation half-up roundings (0.5 pA per LED stream, 0.5 pA x (1 + m) <= 1 pA for
  // the ambient), the Q30 product roundings (0.5 pA ambient, 0.5 pA + 2^-31 env for the
  // area-sampled LED) and the sine table (<= 2.2 LSB of 32768 on the flicker and ballast terms:
  // amb_max * 0.213 * 2.2 / 32768).
  const double amb_max = 5e6;
  const double bound = 0.5 + 0.5 + 1.0 + 0.5 + 0.5 + 0.001 + amb_max * 0.213 * 2.2 / 32768.0;
  double worst = 0;
  int32_t iq[3];
  double ir[3];
  int j = 0;
  for (int n = 0; n < 40000; ++n) {
    while (s.needs_point()) {
      // A changing stimulus: envelopes ramp, ambient wanders up to 5 uA.
      SynthesisPoint pt{};
      for (int pd = 0; pd < 3; ++pd) {
        pt.env[pd][0] = int32_t(100000 + 997 * ((j * (pd + 3)) % 101));
        pt.env[pd][1] = int32_t(50000 + 1301 * ((j * (pd + 7)) % 89));
        pt.ambient[pd] = int32_t(amb_max - 45631 * ((j * (pd + 1)) % 97));
      }
      s.push(pt);
      r.push(pt);
      ++j;
    }
    s.process(iq);
    r.process(ir);
    for (int pd = 0; pd < 3; ++pd) worst = std::max(worst, std::fabs(iq[pd] - ir[pd]));
  }
  std::printf("[ figure   ] twin vs bit-exact, noise off: worst %.3f pA (bound %.3f pA)\n", worst,
              bound);
  EXPECT_LE(worst, bound);
  EXPECT_GT(worst, 0.0);  // the twin is an independent computation, not a copy
}

TEST(SynthesisTest, AreaSampledLedsAgreeWithTwinWithin2pA) {
  SynthesisParams p = quiet();
  p.led[0].area_sampled = true;
  p.led[1].area_sampled = true;
  p.led[0].phase0 = 0x0ABCDEF0u;
  p.led[1].duty_threshold = 0x30000000u;
  Synthesis s(p);
  SynthesisRef r(p);
  // Per LED: interpolation rounding 0.5 pA, Q30 product rounding 0.5 pA, Q30 fraction rounding
  // 2^-31 x 500 nA: 2.001 pA for two LEDs.
  double worst = 0;
  int32_t iq[3];
  double ir[3];
  int j = 0;
  for (int n = 0; n < 40000; ++n) {
    while (s.needs_point()) {
      SynthesisPoint pt{};
      for (int pd = 0; pd < 3; ++pd) {
        pt.env[pd][0] = 500000 - 3331 * ((j * (pd + 2)) % 83);
        pt.env[pd][1] = 20000 + 777 * ((j * (pd + 5)) % 61);
      }
      s.push(pt);
      r.push(pt);
      ++j;
    }
    s.process(iq);
    r.process(ir);
    for (int pd = 0; pd < 3; ++pd) worst = std::max(worst, std::fabs(iq[pd] - ir[pd]));
  }
  EXPECT_LE(worst, 2.001);
  EXPECT_GT(worst, 0.0);
}

namespace {

std::string what_of(const SynthesisParams& p) {
  try {
    Synthesis s(p);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no exception)";
}

}  // namespace

TEST(SynthesisTest, BadParamsThrowNamingTheParameter) {
  struct Case {
    std::string name;
    void (*edit)(SynthesisParams&);
  };
  const Case cases[] = {
      {"synthesis.led[0].freq_mhz", [](SynthesisParams& p) { p.led[0].freq_mhz = 0; }},
      {"synthesis.led[1].freq_mhz", [](SynthesisParams& p) { p.led[1].freq_mhz = 200000000; }},
      {"synthesis.led[1].duty_threshold", [](SynthesisParams& p) { p.led[1].duty_threshold = 0; }},
      {"synthesis.dark_pa", [](SynthesisParams& p) { p.dark_pa = -1; }},
      {"synthesis.flicker.depth_q15", [](SynthesisParams& p) { p.flicker.depth_q15 = -1; }},
      {"synthesis.flicker.harmonics_q15",
       [](SynthesisParams& p) { p.flicker.harmonics_q15.assign(9, 100); }},
      {"synthesis.flicker.harmonics_q15[1]",
       [](SynthesisParams& p) { p.flicker.harmonics_q15[1] = 40000; }},
      {"synthesis.flicker.mains_mhz", [](SynthesisParams& p) { p.flicker.mains_mhz = 0; }},
      {"synthesis.ballast.freq_mhz", [](SynthesisParams& p) { p.ballast.freq_mhz = 250000000; }},
      {"synthesis.ballast.depth_q15", [](SynthesisParams& p) { p.ballast.depth_q15 = 40000; }},
      {"synthesis.pwm.duty_threshold", [](SynthesisParams& p) { p.pwm.duty_threshold = 0; }},
      {"synthesis.pwm.depth_q15", [](SynthesisParams& p) { p.pwm.depth_q15 = -5; }},
      {"synthesis.ambient modulation", [](SynthesisParams& p) { p.pwm.depth_q15 = 32768; }},
      {"synthesis.noise.rf_ohm", [](SynthesisParams& p) { p.noise.rf_ohm = 0; }},
      {"synthesis.noise.temperature_k", [](SynthesisParams& p) { p.noise.temperature_k = -1; }},
      {"synthesis.noise.amp_floor_pa_rthz",
       [](SynthesisParams& p) { p.noise.amp_floor_pa_rthz = NAN; }},
  };
  for (const Case& c : cases) {
    SynthesisParams p;
    c.edit(p);
    const std::string w = what_of(p);
    EXPECT_NE(w.find(c.name), std::string::npos) << c.name << ": " << w;
    EXPECT_THROW(SynthesisRef{p}, std::invalid_argument) << c.name;
  }
  EXPECT_EQ(what_of(SynthesisParams{}), "(no exception)");
}

TEST(SynthesisTest, BadPointsAndOutOfOrderCallsAreRejected) {
  Synthesis s(SynthesisParams{});
  SynthesisPoint pt{};
  pt.env[2][1] = -5;
  try {
    s.push(pt);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("synthesis.point.env[2][1]"), std::string::npos);
  }
  pt = SynthesisPoint{};
  pt.ambient[1] = hc::kSynthesisMaxPointPa + 1;
  EXPECT_THROW(s.push(pt), std::invalid_argument);
  pt = SynthesisPoint{};
  int32_t i[3];
  EXPECT_TRUE(s.needs_point());
  EXPECT_THROW(s.process(i), std::logic_error);  // no point yet
  s.push(pt);
  EXPECT_TRUE(s.needs_point());
  EXPECT_THROW(s.process(i), std::logic_error);  // one point: the segment's end is unknown
  s.push(pt);
  EXPECT_FALSE(s.needs_point());
  EXPECT_THROW(s.push(pt), std::logic_error);  // no room for a third point
  for (uint32_t m = 0; m < kSamplesPerEnvelope; ++m) s.process(i);
  EXPECT_TRUE(s.needs_point());  // one point per segment after the first two
  EXPECT_THROW(s.process(i), std::logic_error);
}

TEST(SynthesisTest, GoldenDigestOfAReferenceScenarioIsPinned) {
  // Any change of numeric behaviour moves these values (same on g++ and clang++, any -O level).
  SynthesisParams p;
  p.ballast = hc::BallastParams::fluorescent();
  p.pwm = hc::PwmParams::led_lamp();
  p.noise.seed = 2026;
  Synthesis s(p);
  hc::Digest stream;
  SynthesisPoint pt = point(250000, 3000000);
  int32_t i[3];
  for (int n = 0; n < 40000; ++n) {  // 100 ms
    while (s.needs_point()) {
      s.push(pt);
      pt.env[1][0] += 2500;
      pt.env[2][1] -= 1500;
      pt.ambient[0] += 10000;
    }
    s.process(i);
    for (int pd = 0; pd < 3; ++pd) stream.i32(i[pd]);
  }
  hc::Digest state;
  s.digest(state);
  std::printf("[ figure   ] golden digests: stream 0x%016llx state 0x%016llx\n",
              static_cast<unsigned long long>(stream.value()),
              static_cast<unsigned long long>(state.value()));
  EXPECT_EQ(stream.value(), 0xf2d185229f643e43ull);
  EXPECT_EQ(state.value(), 0x91a6a1b176093c77ull);
}
