// Lock-in demodulator specifications (docs/dsp/lockin.md). Figures printed with "lockin:" are
// quoted in the doc; each test asserts its acceptance bound.
#include "dsp/lockin.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsp/digest.hpp"
#include "dsp/lockin_ref.hpp"
#include "dsp/nco.hpp"
#include "dsp/prng.hpp"
#include "dsp/units.hpp"

namespace {

using hc::Lockin;
using hc::LockinParams;
using hc::LockinRef;
using hc::MixerKind;

const double kTwoPi = 2.0 * M_PI;

uint32_t word_hz(double hz) {
  return hc::nco::freq_word(static_cast<uint64_t>(std::llround(hz * 1000.0)), hc::kFs);
}
double phase_rad(uint32_t p) {
  return kTwoPi * static_cast<double>(p) / 4294967296.0;
}
uint32_t phase_deg(double deg) {
  return static_cast<uint32_t>(std::llround(deg / 360.0 * 4294967296.0) & 0xFFFFFFFFll);
}

// One input sample of the lock-in: signal and both forms of the reference.
struct Sample {
  int32_t v;
  int32_t sq;
  int16_t sn;
};
using Source = std::function<Sample(uint32_t n)>;

std::vector<int32_t> run(Lockin& lk, uint32_t n, const Source& src) {
  std::vector<int32_t> out(n);
  for (uint32_t i = 0; i < n; ++i) {
    const Sample s = src(i);
    out[i] = lk.process(s.v, s.sq, s.sn);
  }
  return out;
}

double mean_v(const std::vector<int32_t>& y, size_t from, size_t to) {
  double s = 0;
  for (size_t i = from; i < to; ++i) s += hc::volts_from_q27(y[i]);
  return s / static_cast<double>(to - from);
}
double max_abs_v(const std::vector<int32_t>& y, size_t from, size_t to) {
  double m = 0;
  for (size_t i = from; i < to; ++i) m = std::max(m, std::fabs(hc::volts_from_q27(y[i])));
  return m;
}
double db(double ratio) {
  return 20.0 * std::log10(ratio);
}

// A sine carrier of amplitude a_v at f_hz (phase offset deg relative to the reference) into a
// lock-in whose reference is an NCO at f_ref_hz: phase-aligned when f == f_ref and deg == 0.
Source carrier(double a_v, double f_hz, double f_ref_hz, double deg = 0.0) {
  return [=](uint32_t n) {
    const uint32_t w = word_hz(f_hz), wr = word_hz(f_ref_hz);
    // Half a step of start phase keeps square edges off the sample instants: an edge exactly on
    // a sample counts for the later half-period (square_i(0) = +1, square_i(pi) = -1), which
    // would move that edge by half a sample (0.4 deg at 11 kHz).
    const uint32_t p = static_cast<uint32_t>(w * n + w / 2 + phase_deg(deg));
    const uint32_t pr = static_cast<uint32_t>(wr * n + wr / 2);
    return Sample{hc::q27_from_volts(a_v * std::sin(phase_rad(p))), hc::nco::square_i(pr),
                  hc::nco::sin_q15(pr)};
  };
}

LockinParams params(MixerKind m) {
  LockinParams p;
  p.mixer = m;
  return p;
}

// Unity gain, wide rails: the low-pass alone, mixer transparent (ref_square = +1).
LockinParams lpf_only() {
  LockinParams p;
  p.gain = 1.0;
  p.rail_lo_v = -15.0;
  p.rail_hi_v = 15.0;
  return p;
}

// Amplitude and phase of the component at f_hz of y (volts, Q27) over [from, from + n) samples,
// n a whole number of periods, relative to sin(2 pi f t).
std::complex<double> measure(const std::vector<int32_t>& y, double f_hz, size_t from, size_t n) {
  std::complex<double> acc = 0;
  for (size_t i = from; i < from + n; ++i) {
    const double t = kTwoPi * f_hz * static_cast<double>(i) / hc::kFs;
    acc += hc::volts_from_q27(y[i]) * std::complex<double>(std::sin(t), std::cos(t));
  }
  // y = A sin(wt + phi) = A cos(phi) sin(wt) + A sin(phi) cos(wt).
  return 2.0 * acc / static_cast<double>(n);
}

double deg_of(std::complex<double> h) {
  return std::arg(h) * 180.0 / M_PI;
}

}  // namespace

TEST(LockinTest, WideMultiplyIsTheExactlyRoundedProduct) {
  __extension__ typedef __int128 i128;
  hc::prng::Xoshiro256ss rng(7, 1);
  int checked = 0;
  for (int i = 0; i < 200000; ++i) {
    const int64_t x = static_cast<int64_t>(rng.next()) >> 2;  // |x| < 2^62
    const int32_t c = static_cast<int32_t>(rng.next_u32());
    const unsigned n = 1 + static_cast<unsigned>(rng.next() % 62);
    const i128 exact = static_cast<i128>(x) * c;
    if (exact >= (static_cast<i128>(1) << (62 + n)) ||
        -exact >= (static_cast<i128>(1) << (62 + n))) {
      continue;  // the contract: |x c / 2^n| < 2^62
    }
    const i128 p = exact + (static_cast<i128>(1) << (n - 1));
    i128 q = p / (static_cast<i128>(1) << n);
    if (p % (static_cast<i128>(1) << n) != 0 && p < 0) --q;  // floor
    ASSERT_EQ(hc::fx::mul64x32_shr_round(x, c, n), static_cast<int64_t>(q))
        << x << " * " << c << " >> " << n;
    ++checked;
  }
  EXPECT_GT(checked, 80000);  // about half the random (x, c, n) meet the contract
}

TEST(LockinTest, CoefficientsCarry31SignificantBits) {
  const Lockin lk{LockinParams()};
  const double g = std::tan(M_PI * 100.0 / hc::kFs), k = std::sqrt(2.0);
  const double d = 1.0 / (1.0 + g * (g + k));
  const hc::LockinCoeff* c[] = {&lk.coeffs().b1, &lk.coeffs().a2, &lk.coeffs().a3};
  const double want[] = {g * (g + k) * d, g * d, g * g * d};
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(c[i]->mant, 1 << 30);
    EXPECT_NEAR(c[i]->value() / want[i], 1.0, 1e-9);  // 2^-31 relative rounding
  }
  EXPECT_EQ(lk.coeffs().gain.value(), 50.0);
  EXPECT_EQ(lk.coeffs().rail_lo_q27, 0);
  EXPECT_EQ(lk.coeffs().rail_hi_q27, 5 * hc::kOneVolt);
}

TEST(LockinTest, DcGainIsExactlyOne) {
  Lockin lk(lpf_only());
  // Analytic, from the quantised coefficients: 1 by structure (at rest v3 = 0).
  EXPECT_NEAR(std::abs(lk.lpf_response(0.0)), 1.0, 1e-12);  // double evaluation only
  // Measured: DC in, settled DC out, to the LSB.
  for (double v : {1.0, -2.5, 1e-3, 0.123456789}) {
    lk.reset();
    const int32_t x = hc::q27_from_volts(v);
    const auto y = run(lk, 40000, [&](uint32_t) { return Sample{x, 1, 0}; });
    EXPECT_EQ(y.back(), x) << v;
  }
  // Through the default output stage: 50 mV x 50 = 2.5 V.
  Lockin dflt{LockinParams()};
  const int32_t x = hc::q27_from_volts(0.05);
  const auto y = run(dflt, 40000, [&](uint32_t) { return Sample{x, 1, 0}; });
  EXPECT_EQ(y.back(), 50 * x);
}

TEST(LockinTest, PassbandMatchesButterworthPrototypeWithin0p1dBAnd1Degree) {
  Lockin lk(lpf_only());
  for (double f : {10.0, 50.0, 100.0, 200.0}) {
    const std::complex<double> ha = LockinRef::prototype(f, 100.0);
    const std::complex<double> hq = lk.lpf_response(f);
    // Measured: a 1 V sine through the integer filter, settled 50 ms, over 0.1 s (whole periods).
    lk.reset();
    const auto y = run(lk, 60000, [&](uint32_t n) {
      return Sample{hc::q27_from_volts(std::sin(kTwoPi * f * n / hc::kFs)), 1, 0};
    });
    const std::complex<double> hm = measure(y, f, 20000, 40000);
    std::printf(
        "lockin: %5.0f Hz prototype %.5f dB %.4f deg | quantised %+.2e dB %+.2e deg | "
        "measured %+.2e dB %+.2e deg\n",
        f, db(std::abs(ha)), deg_of(ha), db(std::abs(hq / ha)), deg_of(hq / ha),
        db(std::abs(hm / ha)), deg_of(hm / ha));
    EXPECT_LT(std::fabs(db(std::abs(hq / ha))), 0.1) << f;
    EXPECT_LT(std::fabs(deg_of(hq / ha)), 1.0) << f;
    EXPECT_LT(std::fabs(db(std::abs(hm / ha))), 0.1) << f;
    EXPECT_LT(std::fabs(deg_of(hm / ha)), 1.0) << f;
    // Tighter: the integer filter is its quantised transfer function (Q27 output rounding of a
    // 1 V sine: <1e-7 relative, here 1e-5 dB and 1e-3 deg).
    EXPECT_LT(std::fabs(db(std::abs(hm / hq))), 1e-5) << f;
    EXPECT_LT(std::fabs(deg_of(hm / hq)), 1e-3) << f;
  }
}

TEST(LockinTest, StopbandAttenuationAtLeastPrototypeMinus0p1dB) {
  // Phase is not compared here: a -100 dB component's phase has no consequence.
  Lockin lk(lpf_only());
  for (double f : {5e3, 6e3, 11e3, 17e3, 22e3, 34e3, 40e3}) {
    const double aa = -db(std::abs(LockinRef::prototype(f, 100.0)));
    const double aq = -db(std::abs(lk.lpf_response(f)));
    lk.reset();
    const auto y = run(lk, 60000, [&](uint32_t n) {
      return Sample{hc::q27_from_volts(std::sin(kTwoPi * f * n / hc::kFs)), 1, 0};
    });
    const double am = -db(std::abs(measure(y, f, 20000, 40000)));
    std::printf(
        "lockin: %5.0f Hz attenuation prototype %.3f dB, quantised %.3f dB, measured %.3f dB\n", f,
        aa, aq, am);
    EXPECT_GE(aq, aa - 0.1) << f;
    EXPECT_GE(am, aa - 0.1) << f;
  }
}

TEST(LockinTest, LinearWithin0p1PercentOver40dB) {
  // Band-pass output amplitudes 40 mV .. 0.4 mV peak in 10 dB steps at 11 kHz, output measured as
  // the mean over one 10 ms frame after 40 ms of settling.
  for (MixerKind m : {MixerKind::Square, MixerKind::Sine}) {
    // Mixer DC per volt peak: 1/2 for the multiplier; 2/pi for the switch, times the sinc of
    // its one-sample edge box (sin(x)/x, x = pi f / fs: -0.12 % at 11 kHz).
    const double x = M_PI * 11000 / hc::kFs;
    const double conv = m == MixerKind::Square ? 2.0 / M_PI * std::sin(x) / x : 0.5;
    double first = 0;
    for (int step = 0; step <= 4; ++step) {
      const double a = 0.040 * std::pow(10.0, -step / 2.0);
      Lockin lk(params(m));
      const auto y = run(lk, 20000, carrier(a, 11000, 11000));
      const double k = mean_v(y, 16000, 20000) / a;
      if (step == 0) first = k;
      std::printf("lockin: %s mixer, %.4f mV peak -> %.6f mV, gain %.6f (x %s), dev %+.2e\n",
                  m == MixerKind::Square ? "square" : "sine", a * 1e3, k * a * 1e3, k,
                  m == MixerKind::Square ? "2/pi" : "1/2", k / first - 1);
      EXPECT_NEAR(k / first, 1.0, 1e-3) << a;
      // Against the analytic 50 x conv: 1e-3 covers the sampled carrier (|sin| averaged over
      // 400-sample patterns) and the Q15 sine table (1.2 LSB).
      EXPECT_NEAR(k / (50.0 * conv), 1.0, 1e-3) << a;
    }
  }
}

namespace {

// Rejection of an interferer: peak |output| after settling (offset and ripple together) relative
// to the settled output for the same amplitude at the lock-in's own carrier. The low rail is
// moved to -5 V for this measurement: at the default 0 V the negative half of the ripple would
// be clipped away and the rejection would look better than it is.
double rejection_db(double f_in, double f_ref, MixerKind m = MixerKind::Square) {
  LockinParams p = params(m);
  p.rail_lo_v = -5.0;
  const double a = 0.040;
  Lockin own(p), other(p);
  const auto yo = run(own, 32000, carrier(a, f_ref, f_ref));
  const auto yx = run(other, 32000, carrier(a, f_in, f_ref));
  return db(mean_v(yo, 16000, 32000) / max_abs_v(yx, 16000, 32000));
}

}  // namespace

TEST(LockinTest, OtherCarrierRejectedByAtLeast40dB) {
  const double pairs[][2] = {{5e3, 11e3}, {11e3, 5e3}, {11e3, 17e3}, {17e3, 11e3}};
  for (MixerKind m : {MixerKind::Square, MixerKind::Sine}) {
    for (const auto& pr : pairs) {
      const double r = rejection_db(pr[0], pr[1], m);
      std::printf("lockin: %s ref, %.0f kHz into the %.0f kHz lock-in: rejection %.1f dB\n",
                  m == MixerKind::Square ? "square" : "sine", pr[0] / 1e3, pr[1] / 1e3, r);
      EXPECT_GE(r, 40.0) << pr[0] << " into " << pr[1];
    }
  }
  // The naive sampled switch, for comparison: its k-th harmonic aliases onto the other carrier
  // (17 kHz x 117 = 1989 kHz = 5 fs - 11 kHz; 11 kHz x 147 = 1617 kHz = 4 fs + 17 kHz), a DC
  // product of ~1/k whose size depends on the relative phase. Over eight phases its worst case
  // is printed and must sit well below the edge-located switch's.
  for (const auto& pr : pairs) {
    double worst_sampled = 1e9, worst_square = 1e9;
    for (int k = 0; k < 8; ++k) {
      for (MixerKind m : {MixerKind::SquareSampled, MixerKind::Square}) {
        LockinParams p = params(m);
        p.rail_lo_v = -5.0;
        Lockin own(p), other(p);
        const auto yo = run(own, 32000, carrier(0.040, pr[1], pr[1]));
        const auto yx = run(other, 32000, carrier(0.040, pr[0], pr[1], 45.0 * k));
        const double r = db(mean_v(yo, 16000, 32000) / max_abs_v(yx, 16000, 32000));
        double& worst = m == MixerKind::Square ? worst_square : worst_sampled;
        worst = std::min(worst, r);
      }
    }
    std::printf(
        "lockin: %.0f kHz into the %.0f kHz lock-in, worst of 8 phases: sampled switch "
        "%.1f dB, edge-located switch %.1f dB\n",
        pr[0] / 1e3, pr[1] / 1e3, worst_sampled, worst_square);
    EXPECT_GE(worst_square, 60.0);
    // 5 kHz is a multiple of fs / 80: no harmonic of the 5 kHz square folds onto 11 kHz.
    const bool folds = !(pr[0] == 11e3 && pr[1] == 5e3);
    if (folds) {
      EXPECT_LT(worst_sampled, 45.0);
    } else {
      EXPECT_GE(worst_sampled, 60.0);
    }
  }
}

TEST(LockinTest, SquareMixerWithoutSineIsTheSampledSwitch) {
  // With ref_sin_q15 = 0 there is no crossing to locate: the output is bit-identical to
  // SquareSampled (the documented fall-back).
  Lockin a(params(MixerKind::Square)), b(params(MixerKind::SquareSampled));
  const Source src = carrier(0.040, 11000, 11000, 10.0);
  for (uint32_t n = 0; n < 20000; ++n) {
    const Sample s = src(n);
    ASSERT_EQ(a.process(s.v, s.sq, 0), b.process(s.v, s.sq, s.sn)) << n;
  }
}

TEST(LockinTest, Flicker100HzRejectedByAtLeast60dB) {
  for (MixerKind m : {MixerKind::Square, MixerKind::Sine}) {
    for (double fc : {5e3, 11e3, 17e3}) {
      const double r = rejection_db(100.0, fc, m);
      std::printf("lockin: %s ref, 100 Hz into the %.0f kHz lock-in: rejection %.1f dB\n",
                  m == MixerKind::Square ? "square" : "sine", fc / 1e3, r);
      EXPECT_GE(r, 60.0) << fc;
    }
  }
}

TEST(LockinTest, Ballast40kHzRejectedByAtLeast40dB) {
  for (MixerKind m : {MixerKind::Square, MixerKind::Sine}) {
    for (double fc : {5e3, 11e3, 17e3}) {
      const double r = rejection_db(40e3, fc, m);
      std::printf("lockin: %s ref, 40 kHz into the %.0f kHz lock-in: rejection %.1f dB\n",
                  m == MixerKind::Square ? "square" : "sine", fc / 1e3, r);
      EXPECT_GE(r, 40.0) << fc;
    }
  }
}

namespace {

// Resonator band-pass at f0, Q, unity centre gain, bilinear with pre-warping (double; the test's
// stand-in for the chain's band-pass): H(s) = (w0/Q) s / (s^2 + (w0/Q) s + w0^2).
class TestBandpass {
 public:
  TestBandpass(double f0, double q) {
    const double k = std::tan(M_PI * f0 / hc::kFs), n = 1.0 / (1.0 + k / q + k * k);
    b0_ = k / q * n;
    a1_ = 2.0 * (k * k - 1.0) * n;
    a2_ = (1.0 - k / q + k * k) * n;
  }
  double step(double x) {
    const double y = b0_ * x + z1_;
    z1_ = -a1_ * y + z2_;
    z2_ = -b0_ * x - a2_ * y;
    return y;
  }

 private:
  double b0_, a1_, a2_, z1_ = 0, z2_ = 0;
};

enum class Led { Naive, BandLimited };

struct Crosstalk {
  double own_v;        // settled output for the same LED at the lock-in's own carrier
  double nominal_v;    // settled mean, LED at f_a exactly, both squares starting in phase
  double predicted_v;  // gain x mean(mixer input x reference) over the same samples (double)
  double beat_v;       // peak |output| with the LED 0.3 Hz high, over one slowest beat (3.4 s)
};

// A full 0/1 on-off square LED (10 mV at the TIA) at f_a into the lock-in at f_b with the NCO
// reference at f_b, optionally through a Q = 5 band-pass at f_b (unity centre gain: it scales the
// lock-in's own carrier alike, so the ratio is gain-free). The LED is either the naive sampled
// square (hc::nco::square_i, as a sampled switch) or band-limited (its odd harmonics below
// fs / 2 summed in double: no aliases). Rails -5 .. 5 V (see rejection_db).
Crosstalk crosstalk(double f_a, double f_b, MixerKind m, bool bandpass, Led led_kind) {
  LockinParams p = params(m);
  p.rail_lo_v = -5.0;
  const double a = 0.010;
  struct Out {
    double mean, predicted, peak;
  };
  auto run_led = [&](double f_led, uint32_t n, uint32_t settle) {
    Lockin lk(p), mixer(p);
    TestBandpass bp(f_b, 5.0);
    hc::nco::Nco led(word_hz(f_led), 0), ref(word_hz(f_b), 0);
    Out o{0, 0, 0};
    for (uint32_t i = 0; i < n; ++i) {
      const uint32_t pl = led.step();
      double on;
      if (led_kind == Led::Naive) {
        on = hc::nco::square_i(pl) > 0 ? a : 0.0;
      } else {
        // sin(k t) for odd k by the recurrence sin((k+2)t) = 2 cos(2t) sin(kt) - sin((k-2)t).
        const double t = phase_rad(pl), c2 = 2 * std::cos(2 * t);
        double sk = std::sin(t), skm2 = -sk;
        on = a / 2;
        for (int k = 1; k * f_led < hc::kFs / 2.0; k += 2) {
          on += 2 * a / (M_PI * k) * sk;
          const double next = c2 * sk - skm2;
          skm2 = sk;
          sk = next;
        }
      }
      const int32_t x = hc::q27_from_volts(bandpass ? bp.step(on) : on);
      const uint32_t pr = ref.step();
      const int32_t sq = hc::nco::square_i(pr);
      const int16_t sn = hc::nco::sin_q15(pr);
      const double y = hc::volts_from_q27(lk.process(x, sq, sn));
      if (i < settle) {
        mixer.mix(x, sq, sn);  // keeps the mixer's state in step
      } else {
        o.mean += y;
        o.predicted += p.gain * static_cast<double>(mixer.mix(x, sq, sn)) / hc::kOneVolt;
        o.peak = std::max(o.peak, std::fabs(y));
      }
    }
    o.mean /= n - settle;
    o.predicted /= n - settle;
    return o;
  };
  Crosstalk c;
  c.own_v = run_led(f_b, 20000, 16000).mean;
  // Nominal: one 10 ms frame after 40 ms.
  const Out nom = run_led(f_a, 20000, 16000);
  c.nominal_v = nom.mean;
  c.predicted_v = nom.predicted;
  // +0.3 Hz: the LED's k-th harmonic beats at k x 0.3 Hz against a coincident reference line;
  // the fundamental's 0.3 Hz beat is the slowest, so one 3.4 s window sees every envelope.
  c.beat_v = run_led(f_a + 0.3, 16000 + 1360000, 16000).peak;
  return c;
}

}  // namespace

TEST(LockinTest, HarmonicCrosstalkIsTheDcProductOfCoincidentLines) {
  // 11 x 5 kHz = 5 x 11 kHz = 55 kHz (and 17 x 11 = 11 x 17 = 187 kHz): an LED harmonic
  // coincides with a harmonic of the square reference and mixes to DC. In this 400 kHz model the
  // sampled squares also alias (the 11 kHz square's 35th harmonic lands on 15 kHz, its 145th on
  // 5 kHz), so the coincident lines include aliases; the continuous-time value without band-pass
  // would be 1/55 of the own output (-34.8 dB) for 5/11. The figures are printed; asserted: what
  // passes the low-pass is exactly that DC product (the mixer output's mean), and the worst beat
  // envelope stays below -25 dB without band-pass and below -35 dB with it.
  const double pairs[][2] = {{5e3, 11e3}, {11e3, 5e3}, {11e3, 17e3}, {17e3, 11e3}};
  for (Led led : {Led::Naive, Led::BandLimited}) {
    for (bool bp : {false, true}) {
      for (MixerKind m : {MixerKind::Square, MixerKind::Sine}) {
        for (const auto& pr : pairs) {
          const Crosstalk c = crosstalk(pr[0], pr[1], m, bp, led);
          std::printf(
              "lockin: crosstalk %2.0f kHz LED (%s) -> %2.0f kHz lock-in, %s ref, %s: "
              "nominal %.1f dB, +0.3 Hz beat %.1f dB\n",
              pr[0] / 1e3, led == Led::Naive ? "sampled square" : "band-limited", pr[1] / 1e3,
              m == MixerKind::Square ? "square" : "sine", bp ? "Q=5 band-pass" : "no band-pass",
              db(std::fabs(c.nominal_v) / c.own_v), db(c.beat_v / c.own_v));
          // The other mixing products (>= 2 kHz, >= 52 dB down at the low-pass) leave < 1e-4 of
          // the own output in a 10 ms mean.
          EXPECT_NEAR(c.nominal_v, c.predicted_v, 1e-4 * c.own_v);
          EXPECT_LT(db(c.beat_v / c.own_v), bp ? -35.0 : -25.0);
        }
      }
    }
  }
}

TEST(LockinTest, PhaseSensitivityFollowsCosineAndTriangularLaws) {
  const double a = 0.040;
  const uint32_t w = word_hz(11000);
  const double dth = kTwoPi * 11000 / hc::kFs;  // carrier phase per sample
  const double sinc = std::sin(dth / 2) / (dth / 2);
  for (double deg : {0.0, 30.0, 60.0}) {
    const double phi = deg * M_PI / 180.0;
    // Sine carrier, multiplier: 50 x (a/2) cos(phi).
    Lockin sine(params(MixerKind::Sine));
    const double ys = mean_v(run(sine, 20000, carrier(a, 11000, 11000, deg)), 16000, 20000);
    // Sine carrier, switching mixer: 50 x (2a/pi) cos(phi) x sinc (only the reference's
    // fundamental meets a sine; sinc: the one-sample edge box).
    Lockin sq(params(MixerKind::Square));
    const double yq = mean_v(run(sq, 20000, carrier(a, 11000, 11000, deg)), 16000, 20000);
    // On/off square (0/a) into the switching mixer: the correlation of two squares is
    // triangular, 50 x (a/2) (1 - 2 |phi| / pi). The input square has its edges box-filtered
    // over one sample like the reference's (as the TIA's pole rounds a real LED's edges), so the
    // triangle's peak is rounded by the two boxes' triangular kernel: -(2/pi) dth/3 at 0 deg.
    Lockin tri(params(MixerKind::Square));
    const auto yt_all = run(tri, 20000, [&](uint32_t n) {
      const uint32_t pr = w * n + w / 2;  // half a step: edges off the samples (see carrier())
      const double th = phase_rad(static_cast<uint32_t>(pr + phase_deg(deg)));
      const double on = std::clamp(0.5 + std::sin(th) / (dth * std::fabs(std::cos(th))), 0.0, 1.0);
      return Sample{hc::q27_from_volts(a * on), hc::nco::square_i(pr), hc::nco::sin_q15(pr)};
    });
    const double yt = mean_v(yt_all, 16000, 20000);
    const double ws = 25 * a * std::cos(phi), wq = 50 * 2 * a / M_PI * std::cos(phi) * sinc;
    const double wt = 25 * a * (deg == 0.0 ? 1 - 2 / M_PI * dth / 3 : 1 - 2 * phi / M_PI);
    std::printf(
        "lockin: phase %2.0f deg: sine ref %.6f V (cos law %.6f), square ref %.6f V (cos "
        "law %.6f), square input %.6f V (triangular law %.6f)\n",
        deg, ys, ws, yq, wq, yt, wt);
    // Reasons: NCO sine table 1.2 LSB of 32767 (4e-5); the sampled 11 kHz carrier averaged over
    // 400-sample patterns (< 1e-4).
    EXPECT_NEAR(ys, ws, 2e-4 * 25 * a) << deg;
    EXPECT_NEAR(yq, wq, 2e-4 * 50 * 2 * a / M_PI) << deg;
    EXPECT_NEAR(yt, wt, 2e-3 * 25 * a) << deg;
  }
}

TEST(LockinTest, IntegerAgreesWithDoubleTwinAbove120dBSnr) {
  // Realistic band-pass output: 30 mV own carrier at 11 kHz (20 deg off the reference), 30 mV of
  // the other carrier at 17 kHz, 2 mV rms Gaussian noise; 0.1 s, all of it compared.
  for (MixerKind m : {MixerKind::Square, MixerKind::Sine}) {
    Lockin lk(params(m));
    LockinRef ref(params(m));
    hc::prng::Xoshiro256ss rng(2518, 3);
    const uint32_t w = word_hz(11000), w2 = word_hz(17000);
    double sig = 0, err = 0;
    for (uint32_t n = 0; n < 40000; ++n) {
      const double v = 0.030 * std::sin(phase_rad(w * n + phase_deg(20))) +
                       0.030 * std::sin(phase_rad(w2 * n)) + 0.002 * rng.gauss_raw() / 37837.23;
      const int32_t x = hc::q27_from_volts(v);
      const uint32_t pr = w * n;
      const int32_t sq = hc::nco::square_i(pr);
      const int16_t sn = hc::nco::sin_q15(pr);
      const double yi = hc::volts_from_q27(lk.process(x, sq, sn));
      const double yr = ref.process(hc::volts_from_q27(x), sq, sn);
      sig += yr * yr;
      err += (yi - yr) * (yi - yr);
    }
    const double snr = 10 * std::log10(sig / err);
    std::printf("lockin: %s mixer, integer vs double twin: SNR %.1f dB\n",
                m == MixerKind::Square ? "square" : "sine", snr);
    // Q27 output rounding alone (LSB / sqrt(12) on ~0.6 V) would allow ~215 dB; the coefficients'
    // 2^-31 rounding and the multiplier's Q27 rounding leave ~165 dB; the switching mixer's Q15
    // fractional reference on crossing samples (+-2^-16) ~133 dB. 120 dB is 30 dB above the
    // 90 dB the chain needs.
    EXPECT_GE(snr, 120.0);
  }
}

TEST(LockinTest, DeterministicWithDigestOfTheWholeState) {
  auto stream = [](Lockin& lk, hc::Digest& out) {
    hc::prng::Xoshiro256ss rng(11, 0);
    hc::nco::Nco ref(word_hz(5000), 0);
    for (int n = 0; n < 20000; ++n) {
      const int32_t x = static_cast<int32_t>(rng.gauss_scaled(int64_t{1} << 40) >> 16);
      const uint32_t p = ref.step();
      out.i32(lk.process(x, hc::nco::square_i(p), hc::nco::sin_q15(p)));
    }
  };
  LockinParams p;
  p.rail_lo_v = -5.0;
  Lockin a(p), b(p);
  hc::Digest fresh;
  a.digest(fresh);
  hc::Digest oa, ob;
  stream(a, oa);
  stream(b, ob);
  EXPECT_EQ(oa.value(), ob.value());
  hc::Digest sa, sb;
  a.digest(sa);
  b.digest(sb);
  EXPECT_EQ(sa.value(), sb.value());
  EXPECT_NE(sa.value(), fresh.value());
  // Pinned: any change in numeric behaviour changes these (update with a reason).
  EXPECT_EQ(oa.value(), 0x3520762818FE642Eull);
  EXPECT_EQ(sa.value(), 0x71972353B26CB690ull);
  a.reset();
  hc::Digest after_reset;
  a.digest(after_reset);
  EXPECT_EQ(after_reset.value(), fresh.value());
}

namespace {

void expect_throw_naming(const LockinParams& p, const std::string& name) {
  for (int twin = 0; twin < 2; ++twin) {
    try {
      if (twin) {
        LockinRef r(p);
      } else {
        Lockin l(p);
      }
      ADD_FAILURE() << "no throw for " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("lockin." + name), std::string::npos) << e.what();
    }
  }
}

}  // namespace

TEST(LockinTest, BadParamsThrowNamingTheParameter) {
  for (double f : {0.0, -1.0, 200000.0, 250000.0, std::nan("")}) {
    LockinParams p;
    p.lpf_hz = f;
    expect_throw_naming(p, "lpf_hz");
  }
  for (double g : {0.0, -50.0, 2e6, std::nan("")}) {
    LockinParams p;
    p.gain = g;
    expect_throw_naming(p, "gain");
  }
  {
    LockinParams p;
    p.rail_lo_v = 5.0;
    p.rail_hi_v = 0.0;
    expect_throw_naming(p, "rail_hi_v");
    p.rail_lo_v = p.rail_hi_v = 1.0;
    expect_throw_naming(p, "rail_hi_v");
    p.rail_lo_v = -20.0;
    expect_throw_naming(p, "rail_lo_v");
  }
  LockinParams ok;
  ok.lpf_hz = 199999.0;
  EXPECT_NO_THROW(Lockin{ok});
}

TEST(LockinTest, FullScaleInputsStayInsideTheStateRange) {
  // Worst cases for the int64 states: full-scale int32 inputs (+-16 V) as squares at several
  // frequencies (a square at the resonance-free Butterworth still drives both states hardest) and
  // as random +-full-scale, for every mixer. The contract bounds the states by 2^58
  // (mul64x32_shr_round needs < 2^62); the output must sit on a rail or between them.
  const int64_t bound = int64_t{1} << 58;
  for (MixerKind m : {MixerKind::Square, MixerKind::SquareSampled, MixerKind::Sine}) {
    for (double f : {0.0, 30.0, 100.0, 300.0, 11000.0, 199000.0}) {
      LockinParams p = params(m);
      p.rail_lo_v = -15.9;
      p.rail_hi_v = 15.9;
      p.gain = 1.0;
      Lockin lk(p);
      hc::prng::Xoshiro256ss rng(5, 5);
      hc::nco::Nco ref(word_hz(11000), 0), in(word_hz(f), 0);
      int64_t worst = 0;
      for (int n = 0; n < 100000; ++n) {
        const uint32_t pr = ref.step(), pi = in.step();
        const bool hi = f == 0.0 ? (rng.next() >> 63) != 0 : hc::nco::square_i(pi) > 0;
        const int32_t x = hi ? hc::fx::kInt32Max : hc::fx::kInt32Min;
        const int32_t y = lk.process(x, hc::nco::square_i(pr), hc::nco::sin_q15(pr));
        ASSERT_GE(y, lk.coeffs().rail_lo_q27);
        ASSERT_LE(y, lk.coeffs().rail_hi_q27);
        worst = std::max({worst, lk.state1() < 0 ? -lk.state1() : lk.state1(),
                          lk.state2() < 0 ? -lk.state2() : lk.state2()});
      }
      EXPECT_LT(worst, bound) << f;
    }
  }
}
