#include "dsp/pll.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsp/digest.hpp"
#include "dsp/pll_ref.hpp"
#include "dsp/prng.hpp"
#include "dsp/units.hpp"

using hc::kFs;
using hc::Pll;
using hc::PllOut;
using hc::PllParams;
using hc::PllRef;

namespace {

constexpr double kTwoPi = 2.0 * M_PI;
constexpr double kAmplitudeV = 0.1;  // a realistic band-passed carrier sum (docs/dsp.md: 64 mV/pd)
constexpr double kLedOffset = 0.01;  // LED oscillator tolerance: +-1 % of nominal

PllParams params_for(double carrier_hz) {
  PllParams p;
  p.carrier_hz = carrier_hz;
  return p;
}

int samples(double seconds) {
  return static_cast<int>(std::lround(seconds * kFs));
}

// A sine whose frequency may change sample by sample; keeps its true phase (rad) for comparison.
struct Sine {
  double amplitude;
  double phase;
  double next(double f_hz) {
    const double x = amplitude * std::sin(phase);
    phase += kTwoPi * f_hz / kFs;
    if (phase > kTwoPi) phase -= kTwoPi;
    return x;
  }
};

double nco_rad(uint32_t phase) {
  return kTwoPi * static_cast<double>(phase) / 4294967296.0;
}
double wrap_pi(double x) {
  return std::remainder(x, kTwoPi);
}

// Random initial phase in [0, 2 pi) from the project's PRNG (reproducible on every platform).
double random_phase(uint64_t seed) {
  hc::prng::Xoshiro256ss r(seed, 7);
  return kTwoPi * static_cast<double>(r.next_u32()) / 4294967296.0;
}

// First sample index at which the lock flag is set, or -1.
int lock_sample(Pll& pll, double f_hz, double phase0, int n_max, double amplitude = kAmplitudeV) {
  Sine s{amplitude, phase0};
  for (int n = 0; n < n_max; ++n) {
    if (pll.process(hc::q27_from_volts(s.next(f_hz))).locked) return n;
  }
  return -1;
}

// Worst lock time over initial phases on a 1-degree grid (which covers the hang-up near an initial
// error of pi) and both signs of the LED offset, against the design's predicted bound.
void expect_locks_within_predicted_time(double carrier_hz) {
  Pll pll(params_for(carrier_hz));
  const double predicted = pll.design().predicted_lock_time_s(kLedOffset * carrier_hz);
  ASSERT_LE(predicted, 0.020) << "design must lock within 20 ms from a 1 % offset";
  int worst = 0;
  double sum = 0;
  for (int deg = 0; deg < 360; ++deg) {
    for (double sign : {+1.0, -1.0}) {
      pll.reset();
      const int n = lock_sample(pll, carrier_hz * (1 + sign * kLedOffset), kTwoPi * deg / 360.0,
                                samples(0.1));
      ASSERT_GE(n, 0) << "no lock, phase " << deg << " deg, sign " << sign;
      EXPECT_LE(n, samples(predicted)) << "phase " << deg << " deg, sign " << sign;
      worst = std::max(worst, n);
      sum += n;
    }
  }
  std::printf("  [%g Hz, +-1 %%] lock time mean %.2f ms, worst %.2f ms, predicted bound %.2f ms\n",
              carrier_hz, sum / 720 * 1e3 / kFs, worst * 1e3 / kFs, predicted * 1e3);
}

}  // namespace

TEST(PllTest, LocksWithinPredictedTimeAt5kHz) {
  expect_locks_within_predicted_time(5000);
}
TEST(PllTest, LocksWithinPredictedTimeAt11kHz) {
  expect_locks_within_predicted_time(11000);
}
TEST(PllTest, LocksWithinPredictedTimeAt17kHz) {
  expect_locks_within_predicted_time(17000);
}

// Capture (pull-in) range: a type-2 loop pulls in from anywhere inside its tuning range, in
// Gardner's pull-in time, so the capture range equals the lock range (+-5 %) minus a margin.
TEST(PllTest, PullsInFromTheEdgeOfTheLockRange) {
  const double margin = 0.005;
  for (double fc : {5000.0, 11000.0, 17000.0}) {
    for (double sign : {+1.0, -1.0}) {
      Pll pll(params_for(fc));
      const double offset = sign * (pll.params().tuning_range - margin);
      const double predicted = pll.design().predicted_lock_time_s(std::fabs(offset) * fc);
      int worst = 0;
      for (int deg = 0; deg < 360; deg += 45) {
        pll.reset();
        const int n = lock_sample(pll, fc * (1 + offset), kTwoPi * deg / 360, samples(0.2));
        ASSERT_GE(n, 0) << fc << " Hz, offset " << offset << ", phase " << deg;
        EXPECT_LE(n, samples(predicted)) << fc << " Hz, offset " << offset << ", phase " << deg;
        worst = std::max(worst, n);
      }
      std::printf("  [%g Hz, %+.1f %%] pull-in worst %.1f ms, predicted %.1f ms\n", fc,
                  offset * 100, worst * 1e3 / kFs, predicted * 1e3);
    }
  }
}

// Lock (hold-in) range: sweep slowly (300 ms, at most 2.6 kHz/s) from the centre to +-(5 % - 0.5 %)
// and back; the flag must never drop and the NCO must follow the input.
TEST(PllTest, HoldsLockOverTheLockRange) {
  const double margin = 0.005;
  for (double fc : {5000.0, 11000.0, 17000.0}) {
    for (double sign : {+1.0, -1.0}) {
      Pll pll(params_for(fc));
      const double edge = sign * (pll.params().tuning_range - margin);
      Sine s{kAmplitudeV, random_phase(11)};
      const int settle = samples(0.03), sweep = samples(0.3);
      double max_err = 0, nco_hz = 0, input_hz = 0;
      bool dropped = false;
      for (int n = 0; n < settle + 2 * sweep; ++n) {
        const double ramp = n < settle           ? 0.0
                            : n < settle + sweep ? double(n - settle) / sweep
                                                 : double(settle + 2 * sweep - n) / sweep;
        const double f = fc * (1 + edge * ramp);
        const double truth = s.phase;
        const PllOut o = pll.process(hc::q27_from_volts(s.next(f)));
        if (n >= settle) {
          dropped |= !o.locked;
          max_err = std::max(max_err, std::fabs(wrap_pi(nco_rad(o.phase) - truth)));
        }
        if (n >= settle + sweep - samples(0.001) && n < settle + sweep) {
          nco_hz += double(o.freq_word) * kFs / 4294967296.0;
          input_hz += f;
        }
      }
      // At the edge the NCO runs at the input frequency: mean over the last 1 ms (5 to 17 periods
      // of the 2f ripple, which is +-7 Hz at 5 kHz) within 0.1 % of the carrier.
      EXPECT_NEAR(nco_hz, input_hz, 1e-3 * fc * samples(0.001)) << fc;
      EXPECT_FALSE(dropped) << fc << " Hz, sweep to " << edge * 100 << " %";
      // Tracking error of a type-2 loop on a ramp: (d omega / dt) / wn^2 = 0.04 rad at 17 kHz.
      EXPECT_LT(max_err, 0.2) << fc << " Hz";
    }
  }
}

// Outside the lock range (+-(5 % + 2 %)) the NCO sits at its clamp and the flag never asserts.
TEST(PllTest, DoesNotLockOutsideTheLockRange) {
  const double margin = 0.02;
  for (double fc : {5000.0, 11000.0, 17000.0}) {
    for (double sign : {+1.0, -1.0}) {
      Pll pll(params_for(fc));
      const double f = fc * (1 + sign * (pll.params().tuning_range + margin));
      const uint32_t lo = pll.coeffs().w0 - pll.coeffs().dw;
      const uint32_t hi = pll.coeffs().w0 + pll.coeffs().dw;
      Sine s{kAmplitudeV, random_phase(5)};
      bool ever_locked = false, in_range = true;
      int32_t max_metric = INT32_MIN;
      for (int n = 0; n < samples(0.2); ++n) {
        const PllOut o = pll.process(hc::q27_from_volts(s.next(f)));
        ever_locked |= o.locked;
        in_range &= o.freq_word >= lo && o.freq_word <= hi;
        if (n > samples(0.02)) max_metric = std::max(max_metric, o.lock_metric);
      }
      EXPECT_FALSE(ever_locked) << fc << " Hz, input at " << f << " Hz";
      EXPECT_TRUE(in_range) << "anti-windup: NCO left its tuning range at " << fc;
      std::printf("  [%g Hz, input %.0f Hz] max lock metric %.3f (assert at %.2f)\n", fc, f,
                  max_metric / 1073741824.0, pll.params().lock_assert);
    }
  }
}

// Anti-windup: 100 ms of an input beyond the range (+8 %) leave the NCO and its clamped integrator
// inside the +-5 % range; when the input returns to +1 % the loop pulls in, in the time predicted
// for the offset between the NCO's frequency at that moment (mean over the last 1 ms) and the
// input.
TEST(PllTest, RecoversFromOutOfRangeInputWithoutWindup) {
  for (double fc : {5000.0, 11000.0, 17000.0}) {
    Pll pll(params_for(fc));
    Sine s{kAmplitudeV, 0.7};
    double nco_hz = 0;
    for (int n = 0; n < samples(0.1); ++n) {
      const PllOut o = pll.process(hc::q27_from_volts(s.next(fc * 1.08)));
      ASSERT_LE(o.freq_word, pll.coeffs().w0 + pll.coeffs().dw);
      if (n >= samples(0.099)) nco_hz += double(o.freq_word) * kFs / 4294967296.0;
    }
    nco_hz /= samples(0.001);
    const double f = fc * (1 + kLedOffset);
    const double predicted = pll.design().predicted_lock_time_s(std::fabs(nco_hz - f));
    int n = 0;
    while (n < samples(0.2) && !pll.process(hc::q27_from_volts(s.next(f))).locked) ++n;
    EXPECT_LE(n, samples(predicted)) << fc;
    std::printf(
        "  [%g Hz] NCO at %+.2f %% after 100 ms at +8 %%; relock at +1 %% in %.1f ms "
        "(predicted %.1f ms)\n",
        fc, (nco_hz / fc - 1) * 100, n * 1e3 / kFs, predicted * 1e3);
  }
}

// Phase of the NCO (the in-phase reference's phase: square_i(phase) = sign(sin)) against the
// input's true phase, mean over 10 ms after 40 ms of lock. The XOR detector averages the product
// over each sample interval with the comparator edge interpolated, so the grid (0.27 rad per sample
// at 17 kHz) does not quantise the lock point, also at 5 kHz where fs/f = 80 exactly.
TEST(PllTest, PhaseErrorAfterLockBelow10mrad) {
  for (double fc : {5000.0, 11000.0, 17000.0}) {
    for (double offset : {0.0, kLedOffset, -kLedOffset}) {
      Pll pll(params_for(fc));
      Sine s{kAmplitudeV, random_phase(9)};
      const double f = fc * (1 + offset);
      double sum = 0, sum2 = 0;
      int count = 0;
      for (int n = 0; n < samples(0.05); ++n) {
        const double truth = s.phase;
        const PllOut o = pll.process(hc::q27_from_volts(s.next(f)));
        if (n >= samples(0.04)) {
          const double e = wrap_pi(nco_rad(o.phase) - truth);
          sum += e;
          sum2 += e * e;
          ++count;
        }
      }
      const double mean = sum / count;
      const double ripple = std::sqrt(sum2 / count - mean * mean);
      EXPECT_LT(std::fabs(mean), 0.01) << fc << " Hz, offset " << offset;
      // The 2f ripple left by the ripple pole: (4/pi) kp (fp / 2f) / (2 pi 2f) = 2.8 mrad peak at
      // 5 kHz, 1/f^2 above.
      EXPECT_LT(ripple, 0.003) << fc << " Hz, offset " << offset;
      std::printf("  [%g Hz, %+.0f %%] mean phase error %.2e rad, rms ripple %.2e rad\n", fc,
                  offset * 100, mean, ripple);
    }
  }
}

// Once locked, ref_i is the sign of the input on (almost) every sample: it is the mixer reference.
TEST(PllTest, InPhaseReferenceMatchesInputSign) {
  for (double fc : {5000.0, 11000.0, 17000.0}) {
    Pll pll(params_for(fc));
    Sine s{kAmplitudeV, random_phase(4)};
    int agree = 0, total = 0;
    for (int n = 0; n < samples(0.06); ++n) {
      const double x = s.next(fc * 1.01);
      const PllOut o = pll.process(hc::q27_from_volts(x));
      if (n >= samples(0.04)) {
        agree += (x >= 0 ? 1 : -1) == o.ref_i;
        ++total;
      }
    }
    // A disagreement can only occur on a sample next to a zero crossing: 2 per period of
    // fs/f samples; with a phase error under 0.01 rad that is < 1 % of the samples.
    EXPECT_GT(double(agree) / total, 0.99) << fc;
  }
}

// The hard limiter makes the loop independent of amplitude: 10 mV and 1 V lock identically.
TEST(PllTest, LoopDynamicsDoNotDependOnAmplitude) {
  for (double fc : {5000.0, 17000.0}) {
    Pll a(params_for(fc)), b(params_for(fc));
    const int na = lock_sample(a, fc * 1.01, 1.0, samples(0.05), 0.01);
    const int nb = lock_sample(b, fc * 1.01, 1.0, samples(0.05), 1.0);
    ASSERT_GE(na, 0);
    // Only the interpolated crossing positions differ (by the Q27 rounding of the input).
    EXPECT_NEAR(na, nb, 2) << fc;
  }
}

// Lock detector: asserts with the carrier, deasserts within tau ln(1 / 0.3) = 3.6 ms (+10 % for the
// 1f ripple of the detector output) when the input goes to zero or to noise only, and never
// asserts on noise alone.
TEST(PllTest, LockDetectorFollowsTheCarrier) {
  for (double fc : {5000.0, 11000.0, 17000.0}) {
    for (bool noise_only : {false, true}) {
      Pll pll(params_for(fc));
      const double bound = 1.1 * pll.design().predicted_unlock_time_s();
      Sine s{kAmplitudeV, random_phase(2)};
      hc::prng::Xoshiro256ss rng(42, 1);
      const int on = samples(0.04);
      int dropped_at = -1;
      bool locked_at_removal = false;
      for (int n = 0; n < on + samples(0.05); ++n) {
        const double carrier = s.next(fc * 1.01);
        const double noise = 0.03 * rng.gauss_raw() / 37837.23;
        const double x = n < on ? carrier : (noise_only ? noise : 0.0);
        const PllOut o = pll.process(hc::q27_from_volts(x));
        if (n == on - 1) locked_at_removal = o.locked;
        if (n >= on && !o.locked && dropped_at < 0) dropped_at = n - on;
      }
      ASSERT_TRUE(locked_at_removal) << fc;
      ASSERT_GE(dropped_at, 0) << fc << (noise_only ? " noise" : " zero");
      EXPECT_LE(dropped_at, samples(bound)) << fc << (noise_only ? " noise" : " zero");
      std::printf("  [%g Hz, %s] unlock after %.2f ms (bound %.2f ms)\n", fc,
                  noise_only ? "noise" : "zero", dropped_at * 1e3 / kFs, bound * 1e3);
    }
  }
  Pll pll(params_for(11000));
  hc::prng::Xoshiro256ss rng(43, 1);
  bool ever = false;
  for (int n = 0; n < samples(0.2); ++n) {
    ever |= pll.process(hc::q27_from_volts(0.03 * rng.gauss_raw() / 37837.23)).locked;
  }
  EXPECT_FALSE(ever) << "lock flag on noise only";
}

namespace {

// RBJ band-pass (0 dB at the centre), the shape of the chain's 2nd-order Q = 5 band-pass.
struct Bandpass {
  double b0, b2, a1, a2, x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  Bandpass(double f0, double q) {
    const double w = kTwoPi * f0 / kFs, al = std::sin(w) / (2 * q), a0 = 1 + al;
    b0 = al / a0;
    b2 = -al / a0;
    a1 = -2 * std::cos(w) / a0;
    a2 = (1 - al) / a0;
  }
  double step(double x) {
    const double y = b0 * x + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = y;
    return y;
  }
};

}  // namespace

// 10 dB SNR in the band-pass bandwidth (noise band-passed at Q = 5 like the chain's). Linear
// theory: sigma_phi^2 = B_L / (SNR * B_i), B_L = 333 Hz loop noise bandwidth, B_i = (pi/2) f0/Q
// the band-pass noise bandwidth: 0.098 rad at 11 kHz. The hard limiter adds up to ~pi/4 in noise
// power at this SNR and the noise is not white inside the loop band; the bound is 1.5x linear
// theory, and the loop must lock within the noiseless prediction +50 % and stay locked.
TEST(PllTest, LocksAndTracksAt10dBSnr) {
  for (double fc : {5000.0, 11000.0, 17000.0}) {
    Pll pll(params_for(fc));
    const int n_total = samples(0.25), n_meas = samples(0.05);
    // Band-passed Gaussian noise, scaled to 10 dB below the carrier's power A^2/2.
    Bandpass bp(fc, 5.0);
    hc::prng::Xoshiro256ss rng(2024, 3);
    std::vector<double> noise(static_cast<size_t>(n_total));
    double power = 0;
    for (int k = 0; k < 4000; ++k) bp.step(rng.gauss_raw());  // settle the filter
    for (auto& v : noise) {
      v = bp.step(rng.gauss_raw());
      power += v * v;
    }
    const double scale = std::sqrt(kAmplitudeV * kAmplitudeV / 2 / 10 / (power / n_total));
    Sine s{kAmplitudeV, random_phase(8)};
    const double f = fc * 1.01;
    int locked_at = -1, unlocked_samples = 0;
    double sum = 0, sum2 = 0, metric = 0;
    for (int n = 0; n < n_total; ++n) {
      const double truth = s.phase;
      const PllOut o = pll.process(hc::q27_from_volts(s.next(f) + scale * noise[size_t(n)]));
      if (o.locked && locked_at < 0) locked_at = n;
      if (n >= n_meas) {
        unlocked_samples += !o.locked;
        metric += o.lock_metric / 1073741824.0;
        const double e = wrap_pi(nco_rad(o.phase) - truth);
        sum += e;
        sum2 += e * e;
      }
    }
    const int m = n_total - n_meas;
    const double mean = sum / m, rms = std::sqrt(sum2 / m - mean * mean);
    const double bi = M_PI / 2 * fc / 5.0;
    const double theory = std::sqrt(pll.design().noise_bw_hz / (10.0 * bi));
    ASSERT_GE(locked_at, 0) << fc;
    EXPECT_LE(locked_at, samples(1.5 * pll.design().predicted_lock_time_s(0.01 * fc))) << fc;
    EXPECT_EQ(unlocked_samples, 0) << fc;
    EXPECT_LT(rms, 1.5 * theory) << fc;
    EXPECT_LT(std::fabs(mean), 0.05) << fc;  // 0.05 rad: 3 sigma of a 200 ms mean of the jitter
    std::printf(
        "  [%g Hz, 10 dB] lock %.2f ms, rms jitter %.4f rad (linear theory %.4f), mean %.4f, "
        "mean lock metric %.3f\n",
        fc, locked_at * 1e3 / kFs, rms, theory, mean, metric / m);
  }
}

namespace {

uint64_t run_digest(Pll& pll, uint64_t seed, double f, int n, uint64_t* stream = nullptr) {
  hc::prng::Xoshiro256ss rng(seed, 0);
  Sine s{kAmplitudeV, 0.5};
  hc::Digest out;
  for (int k = 0; k < n; ++k) {
    const double x = s.next(f) + 0.01 * rng.gauss_raw() / 37837.23;
    const PllOut o = pll.process(hc::q27_from_volts(x));
    out.u32(o.phase);
    out.u32(o.freq_word);
    out.i32(o.pd);
    out.i32(o.lock_metric);
    out.i32(o.ref_sin_q15);
    out.byte(o.locked);
  }
  if (stream) *stream = out.value();
  hc::Digest st;
  pll.digest(st);
  return st.value();
}

}  // namespace

TEST(PllTest, SameInputGivesSameDigest) {
  Pll a(params_for(17000)), b(params_for(17000));
  uint64_t sa = 0, sb = 0, sc = 0;
  const uint64_t da = run_digest(a, 1, 17100, 20000, &sa);
  const uint64_t db = run_digest(b, 1, 17100, 20000, &sb);
  EXPECT_EQ(da, db);
  EXPECT_EQ(sa, sb);
  a.reset();
  EXPECT_EQ(run_digest(a, 1, 17100, 20000, &sc), da) << "reset() restores the initial state";
  EXPECT_EQ(sc, sa);
  a.reset();
  EXPECT_NE(run_digest(a, 2, 17100, 20000), da) << "the digest sees the state";
  hc::Digest fresh1, fresh2;
  Pll c(params_for(17000));
  c.digest(fresh1);
  a.reset();
  a.digest(fresh2);
  EXPECT_EQ(fresh1.value(), fresh2.value());
}

// A run whose input is built from integers only (NCO sine, xoshiro noise), so that the expected
// digests below hold on every compiler, optimisation level and architecture: a change here means
// the bit-exact behaviour changed (regenerate the vector sets).
TEST(PllTest, IntegerInputRunDigestIsPinned) {
  Pll pll(params_for(17000));
  hc::nco::Nco in(hc::nco::freq_word(17170000, kFs), 0x12345678u);
  hc::prng::Xoshiro256ss rng(77, 2);
  hc::Digest out;
  bool locked = false;
  for (int n = 0; n < samples(0.05); ++n) {
    // 409 * 32767 LSB = 0.1 V in Q27; noise 8 * 37837 LSB = 2.3 mV rms.
    const int32_t x = hc::nco::sin_q15(in.step()) * 409 + rng.gauss_raw() * 8;
    const PllOut o = pll.process(x);
    out.u32(o.phase);
    out.u32(o.freq_word);
    out.i32(o.pd);
    out.i32(o.lock_metric);
    locked = o.locked;
  }
  hc::Digest st;
  pll.digest(st);
  EXPECT_TRUE(locked);
  EXPECT_EQ(out.value(), 15168081796614487641ull) << std::hex << out.value();
  EXPECT_EQ(st.value(), 17364300339266925121ull) << std::hex << st.value();
}

// Coefficients of the default 11 kHz design, pinned (a vector set records them; a change is a
// reviewable diff here).
TEST(PllTest, DefaultCoefficientsArePinned) {
  const Pll pll(params_for(11000));
  const hc::PllCoeffs& c = pll.coeffs();
  EXPECT_EQ(c.w0, hc::nco::freq_word(11000000, kFs));
  EXPECT_EQ(c.dw, static_cast<uint32_t>(std::llround(c.w0 * 0.05)));
  // kp = pi zeta wn * 2^32 / (2 pi fs) words; ki = (pi/2) wn^2 / fs * 2^32 / (2 pi fs) * 2^16.
  EXPECT_EQ(c.kp, std::llround(M_PI * 0.707 * kTwoPi * 100 * 4294967296.0 / (kTwoPi * kFs)));
  EXPECT_EQ(c.ki, std::llround(M_PI / 2 * std::pow(kTwoPi * 100, 2) / kFs * 4294967296.0 /
                               (kTwoPi * kFs) * 65536.0));
  EXPECT_EQ(c.assert_q30, 644245094);    // 0.6 * 2^30
  EXPECT_EQ(c.deassert_q30, 322122547);  // 0.3 * 2^30
  EXPECT_EQ(c.hysteresis_q27, 0);
}

// The double twin runs the same loop; after lock the two NCO phases agree to < 0.01 rad (the
// integer loop's coefficient rounding is < 1e-6 relative; a comparator or edge decision that
// differs moves the phase by at most 2 kp 2 pi / 2^32 = 7 mrad before the ripple pole).
TEST(PllTest, TwinAgreesWithBitExactLoop) {
  for (double fc : {5000.0, 11000.0, 17000.0}) {
    for (double offset : {kLedOffset, -0.04}) {
      Pll pll(params_for(fc));
      PllRef ref(params_for(fc));
      Sine s{kAmplitudeV, random_phase(6)};
      const double f = fc * (1 + offset);
      const double t_lock = pll.design().predicted_lock_time_s(std::fabs(offset) * fc);
      int lock_pll = -1, lock_ref = -1;
      double max_diff = 0, max_diff_pull_in = 0, max_pd = 0, max_metric = 0;
      for (int n = 0; n < samples(t_lock) + samples(0.05); ++n) {
        const double x = s.next(f);
        const PllOut o = pll.process(hc::q27_from_volts(x));
        const hc::PllRefOut r = ref.process(hc::volts_from_q27(hc::q27_from_volts(x)));
        if (o.locked && lock_pll < 0) lock_pll = n;
        if (r.locked && lock_ref < 0) lock_ref = n;
        const double diff = std::fabs(wrap_pi(nco_rad(o.phase) - kTwoPi * r.phase));
        max_diff_pull_in = std::max(max_diff_pull_in, diff);
        if (n >= samples(t_lock)) {
          max_diff = std::max(max_diff, diff);
          max_pd = std::max(max_pd, std::fabs(o.pd / 32768.0 - r.pd));
          max_metric =
              std::max(max_metric, std::fabs(o.lock_metric / 1073741824.0 - r.lock_metric));
        }
      }
      EXPECT_LT(max_diff, 0.01) << fc << " " << offset;
      EXPECT_NEAR(lock_pll, lock_ref, samples(1e-4)) << fc << " " << offset;  // 0.1 ms
      EXPECT_LT(max_metric, 1e-3) << fc << " " << offset;  // 1e-3: decisions equal, Q30 rounding
      // Also during pull-in, with cycle slips: the two loops take the same trajectory.
      EXPECT_LT(max_diff_pull_in, 0.01) << fc << " " << offset;
      std::printf(
          "  [%g Hz, %+.0f %%] twin: max phase diff %.2e rad after lock, %.2e from reset, "
          "max pd diff %.2e\n",
          fc, offset * 100, max_diff, max_diff_pull_in, max_pd);
    }
  }
}

// With hysteresis h the comparator ignores inputs below h (no lock) and still locks above it.
TEST(PllTest, HysteresisIgnoresInputsBelowThreshold) {
  PllParams p = params_for(11000);
  p.hysteresis_v = 0.05;
  Pll pll(p);
  EXPECT_EQ(lock_sample(pll, 11110, 0.3, samples(0.1), 0.04), -1);
  pll.reset();
  const int n = lock_sample(pll, 11110, 0.3, samples(0.1), 0.1);
  EXPECT_GE(n, 0);
  EXPECT_LE(n, samples(pll.design().predicted_lock_time_s(110)));
}

namespace {

void expect_bad(const std::function<void(PllParams&)>& edit, const std::string& name) {
  PllParams p;
  edit(p);
  try {
    Pll pll(p);
    ADD_FAILURE() << "no throw for " << name;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pll." + name), std::string::npos) << e.what();
  }
  try {
    PllRef ref(p);
    ADD_FAILURE() << "twin: no throw for " << name;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pll." + name), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(PllTest, BadParamsThrowNamingTheParameter) {
  expect_bad([](PllParams& p) { p.carrier_hz = 0; }, "carrier_hz");
  expect_bad([](PllParams& p) { p.carrier_hz = -5000; }, "carrier_hz");
  expect_bad([](PllParams& p) { p.carrier_hz = 200000; }, "carrier_hz");
  expect_bad([](PllParams& p) { p.carrier_hz = 195000; }, "carrier_hz");  // +5 % above fs/2
  expect_bad([](PllParams& p) { p.zeta = 0; }, "zeta");
  expect_bad([](PllParams& p) { p.zeta = -0.7; }, "zeta");
  expect_bad([](PllParams& p) { p.fn_hz = 0; }, "fn_hz");
  expect_bad([](PllParams& p) { p.fn_hz = -100; }, "fn_hz");
  expect_bad([](PllParams& p) { p.fn_hz = 1500; }, "fn_hz");  // > carrier / 10
  expect_bad(
      [](PllParams& p) {
        p.carrier_hz = 100000;
        p.fn_hz = 5000;  // > fs / 200
      },
      "fn_hz");
  expect_bad([](PllParams& p) { p.tuning_range = 0; }, "tuning_range");
  expect_bad([](PllParams& p) { p.tuning_range = 0.5; }, "tuning_range");
  expect_bad([](PllParams& p) { p.tuning_range = -0.05; }, "tuning_range");
  expect_bad([](PllParams& p) { p.ripple_pole_hz = 200; }, "ripple_pole_hz");
  expect_bad([](PllParams& p) { p.lock_tau_s = 0; }, "lock_tau_s");
  expect_bad([](PllParams& p) { p.lock_assert = 1.2; }, "lock_assert");
  expect_bad([](PllParams& p) { p.lock_deassert = 0.7; }, "lock_deassert");  // above assert
  expect_bad([](PllParams& p) { p.lock_deassert = 0; }, "lock_deassert");
  expect_bad([](PllParams& p) { p.hysteresis_v = -0.1; }, "hysteresis_v");
  expect_bad([](PllParams& p) { p.carrier_hz = NAN; }, "carrier_hz");
  EXPECT_NO_THROW({ Pll ok(params_for(5000)); });
  EXPECT_NO_THROW({ Pll ok(params_for(17000)); });
}

__extension__ typedef __int128 int128;

// The exact 95-bit product used by the ripple pole rounds half up like a wide multiply would.
TEST(PllTest, ExactQ30MultiplyMatchesWideProduct) {
  const int64_t ds[] = {0,
                        1,
                        -1,
                        123456789,
                        -123456789,
                        (int64_t{1} << 50) + 12345,
                        -(int64_t{1} << 50) - 777,
                        (int64_t{1} << 30) - 1,
                        -(int64_t{1} << 30)};
  const int32_t as[] = {0, 1, 16739000, (1 << 30) - 1, 1 << 30};
  for (int64_t d : ds) {
    for (int32_t a : as) {
      const int128 p = static_cast<int128>(d) * a + (static_cast<int128>(1) << 29);
      int128 q = p / (static_cast<int128>(1) << 30);
      if (p % (static_cast<int128>(1) << 30) != 0 && p < 0) --q;  // floor
      EXPECT_EQ(Pll::mul_q30_exact(d, a), static_cast<int64_t>(q)) << d << " * " << a;
    }
  }
}
