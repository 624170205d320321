#include "dsp/tia.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsp/digest.hpp"
#include "dsp/tia_ref.hpp"
#include "dsp/units.hpp"
#include "tests/common/response.hpp"

using hc::Tia;
using hc::TiaParams;
using hc::TiaRef;
namespace d = hc::afe_design;

namespace {

using hc::test::db_err;
using hc::test::deg_err;
using hc::test::kPi;
using hc::test::kTestHz;
using hc::test::sine_fit;
const double kFs = hc::test::kFsHz;

int32_t pa(double amps) {
  return static_cast<int32_t>(std::llround(amps * 1e12));
}

// Drive a fresh Tia with dc + amp cos(2 pi f n / fs) (amperes); fit after `settle` samples.
std::complex<double> measure(const TiaParams& p, double dc, double amp, double f, size_t settle,
                             size_t fit) {
  Tia tia(p);
  std::vector<double> y(settle + fit);
  for (size_t n = 0; n < y.size(); ++n) {
    const double i = dc + amp * std::cos(2 * kPi * f * static_cast<double>(n) / kFs);
    y[n] = hc::volts_from_q27(tia.process(pa(i)));
  }
  return sine_fit(y, settle, f) / amp;  // V/A
}

// Photocurrent test signal (pA): 3 uA ambient, flicker, three carriers, ballast; < 2.4 V out.
double multitone_pa(size_t n) {
  const double t = static_cast<double>(n) / kFs;
  return 3e6 + 2e6 * std::sin(2 * kPi * 100.0 * t) + 1e6 * std::sin(2 * kPi * 5000.0 * t + 0.3) +
         1e6 * std::sin(2 * kPi * 11000.0 * t + 1.1) + 1e6 * std::sin(2 * kPi * 17000.0 * t + 2.0) +
         2e6 * std::sin(2 * kPi * 40000.0 * t);
}

}  // namespace

// Acceptance (a): the response evaluated in double from the quantised integer coefficients (TIA
// section and coupling high-pass) matches Rf / (1 + s Rf Cf) * s / (s + wc) within 0.1 dB and
// 1 deg at every test frequency; each part on its own as well. Design residual (docs/dsp/afe.md):
// 0.005 dB, 0.02 deg.
TEST(TiaTest, QuantisedResponseMatchesAnalogWithinTenthDbAndOneDegree) {
  const Tia tia(TiaParams{});
  const auto& p = tia.params();
  for (double f : kTestHz) {
    const auto h = d::tia_response(tia.coeffs(), f);
    const auto ref = d::tia_analog(p, f);
    const auto hp = d::tia_hp_response(tia.coeffs(), f);
    const auto hp_ref = d::tia_hp_analog(p, f);
    std::printf("f %5.0f  |H| %9.1f V/A  err %+.5f dB %+.5f deg  (coupling %+.6f dB %+.5f deg)\n",
                f, std::abs(ref), db_err(h, ref), deg_err(h, ref), db_err(hp, hp_ref),
                deg_err(hp, hp_ref));
    EXPECT_LT(std::fabs(db_err(h, ref)), 0.1) << f;
    EXPECT_LT(std::fabs(deg_err(h, ref)), 1.0) << f;
    // The TIA section alone (gain and pole), Q27 LSB per pA -> V/A.
    const auto lp = d::response(tia.coeffs().tia, f, kFs) * (1e12 / hc::kOneVolt);
    EXPECT_LT(std::fabs(db_err(lp, d::tia_lp_analog(p, f))), 0.1) << f;
    EXPECT_LT(std::fabs(deg_err(lp, d::tia_lp_analog(p, f))), 1.0) << f;
    EXPECT_LT(std::fabs(db_err(hp, hp_ref)), 0.1) << f;
    EXPECT_LT(std::fabs(deg_err(hp, hp_ref)), 1.0) << f;
    EXPECT_LT(std::fabs(db_err(h, ref)), 0.01) << f;  // the stated design residual
    EXPECT_LT(std::fabs(deg_err(h, ref)), 0.05) << f;
  }
}

// The coupling stage's 64x32 multiply is exact: floor(d c / 2^n + 1/2) against 128-bit
// arithmetic, over edge values and a pseudo-random sweep of the ranges the stage uses.
TEST(TiaTest, Mul64x32ShiftRoundIsExact) {
  __extension__ typedef __int128 i128;
  auto want = [](int64_t dd, int32_t cc, unsigned n) {
    const i128 p = static_cast<i128>(dd) * cc + (static_cast<i128>(1) << (n - 1));
    i128 q = p / (static_cast<i128>(1) << n);
    if (p < 0 && q * (static_cast<i128>(1) << n) != p) --q;  // floor
    return static_cast<int64_t>(q);
  };
  const int64_t ds[] = {0,
                        1,
                        -1,
                        (int64_t{1} << 56) - 1,
                        -(int64_t{1} << 56),
                        0xFFFFFFFFll,
                        -0x100000000ll,
                        123456789012345ll,
                        -987654321098765ll};
  const int32_t cs[] = {0, 1, -1, 1292284355, hc::fx::kInt32Max, hc::fx::kInt32Min, 77};
  for (int64_t dd : ds) {
    for (int32_t cc : cs) {
      for (unsigned n : {33u, 38u, 50u, 62u}) {
        ASSERT_EQ(hc::fx::mul64x32_shr_round(dd, cc, n), want(dd, cc, n))
            << dd << " " << cc << " " << n;
      }
    }
  }
  uint64_t x = 0x9E3779B97F4A7C15ull;
  for (int k = 0; k < 100000; ++k) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    const int64_t dd = static_cast<int64_t>(x) >> 7;  // |d| < 2^56
    const int32_t cc = static_cast<int32_t>(x >> 32);
    const unsigned n = 33u + static_cast<unsigned>(x % 30u);
    ASSERT_EQ(hc::fx::mul64x32_shr_round(dd, cc, n), want(dd, cc, n))
        << dd << " " << cc << " " << n;
  }
}

// The coefficient formats stated in dsp/tia.hpp: TIA section Q26 (LSB per pA), coupling leak
// c = 1 - e^{-2 pi 300 / 400000} in Q38.
TEST(TiaTest, DefaultCoefficientFormatsAreAsDocumented) {
  const Tia tia(TiaParams{});
  EXPECT_EQ(tia.coeffs().tia.shift, 26u);
  EXPECT_EQ(tia.coeffs().tia.a2, 0);
  EXPECT_EQ(tia.coeffs().hp_shift, 38u);
  EXPECT_EQ(tia.coeffs().hp_c, 1292284355);
  EXPECT_EQ(tia.coeffs().rail, hc::q27_from_volts(2.4));
}

// The coupling high-pass passes the carriers with the analog gain to 0.1 % or better (the
// lock-in's linearity budget) and is exactly 1 at Nyquist.
TEST(TiaTest, CouplingPassbandGainIsUnityToTheLockinBudget) {
  const Tia tia(TiaParams{});
  for (double f : {5000.0, 11000.0, 17000.0}) {
    const double g = std::abs(d::tia_hp_response(tia.coeffs(), f));
    const double g_ref = std::abs(d::tia_hp_analog(tia.params(), f));
    EXPECT_NEAR(g / g_ref, 1.0, 1e-5) << f;
  }
  EXPECT_NEAR(std::abs(d::tia_hp_response(tia.coeffs(), kFs / 2)), 1.0, 1e-12);
}

// Acceptance (b): the integer block driven by a 10 uA sine (1 V at the TIA), 20 ms to settle
// (38 coupling time constants), 20 ms fitted. Against the analog response: 0.1 dB / 1 deg plus a
// quantisation allowance of 0.001 dB / 0.01 deg (input rounded to 1 pA = 1e-7 of the amplitude,
// output rounding 0.3 LSB rms against >= 3e7 LSB). Against the quantised coefficients' response:
// within the allowance alone (process() implements coeffs()).
TEST(TiaTest, SineResponseOfIntegerBlockMatchesAnalog) {
  const TiaParams p;
  const Tia tia(p);
  for (double f : kTestHz) {
    const auto h = measure(p, 0.0, 10e-6, f, 8000, 8000);
    const auto ref = d::tia_analog(p, f);
    const auto hq = d::tia_response(tia.coeffs(), f);
    EXPECT_LT(std::fabs(db_err(h, ref)), 0.1 + 0.001) << f;
    EXPECT_LT(std::fabs(deg_err(h, ref)), 1.0 + 0.01) << f;
    EXPECT_LT(std::fabs(db_err(h, hq)), 0.001) << f;
    EXPECT_LT(std::fabs(deg_err(h, hq)), 0.01) << f;
  }
}

// Positive photocurrent gives positive voltage (the real TIA's inversion is documented in
// dsp/tia.hpp): a 1 uA step gives +100 mV at the TIA, seen through the coupling as a step that
// decays with the 0.53 ms coupling time constant. On an ideal sampled step the fitted TIA section
// overshoots by 9.5 % for one sample (its response above 45 kHz, docs/dsp/afe.md), then follows
// the analog step response I Rf wp / (wp - wc) (e^{-wc t} - e^{-wp t}) within 0.1 %.
TEST(TiaTest, PositiveCurrentGivesPositiveVoltageOfIRf) {
  Tia tia(TiaParams{});
  std::vector<double> y;
  for (int n = 0; n < 40; ++n) y.push_back(hc::volts_from_q27(tia.process(pa(1e-6))));
  EXPECT_GT(y[0], 0.05);
  EXPECT_LT(*std::max_element(y.begin(), y.end()), 0.1 * 1.096);
  for (size_t n = 8; n < y.size(); ++n) {
    // A sampled step x[n] = 1 for n >= 0 is, for a filter that matches the analog phase, a step
    // at t = -T/2 (its bandlimited interpolation crosses 1/2 there).
    const double t = (static_cast<double>(n) + 0.5) / kFs, wp = 1.0 / (100e3 * 10e-12),
                 wc = 2 * kPi * 300.0;
    const double want = 0.1 * wp / (wp - wc) * (std::exp(-wc * t) - std::exp(-wp * t));
    EXPECT_NEAR(y[n], want, 1e-3 * want) << n;
  }
}

// Ambient DC is removed completely: 5 uA of daylight (0.5 V at the TIA) leaves exactly 0 V after
// the coupling has settled (the integer state has 24 bits below the output LSB: no dead band).
TEST(TiaTest, AmbientDcIsRemovedExactly) {
  for (double dc : {5e-6, 2e-9, 1e-12, -3e-12}) {
    Tia tia(TiaParams{});
    int32_t last = 1;
    for (int n = 0; n < 16000; ++n) last = tia.process(pa(dc));
    EXPECT_EQ(last, 0) << dc;
  }
}

// A 20 pA carrier (2 uV, 268 LSB at the output) passes with the analog gain: small signals are
// not lost in the coupling state. Allowance 0.05 dB: output rounding 0.3 LSB rms over 8000
// samples against a 268 LSB amplitude.
TEST(TiaTest, TwentyPicoampCarrierPassesWithAnalogGain) {
  const TiaParams p;
  const auto h = measure(p, 2e-9, 20e-12, 11000.0, 8000, 8000);
  EXPECT_LT(std::fabs(db_err(h, d::tia_analog(p, 11000.0))), 0.05);
}

// Daylight (5 uA, 0.5 V) leaves the TIA linear: a 100 nA carrier gives its 10 mV. Thirty
// microamps (3 V) drive the TIA into its 2.4 V rail before the coupling, and the carrier is gone:
// the coupled output settles to exactly 0.
TEST(TiaTest, DaylightDoesNotSaturateButThirtyMicroampsDoes) {
  const TiaParams p;
  const auto lin = measure(p, 5e-6, 100e-9, 11000.0, 8000, 8000);
  EXPECT_LT(std::fabs(db_err(lin, d::tia_analog(p, 11000.0))), 0.01);
  Tia tia(p);
  int32_t peak = 0;
  for (int n = 0; n < 16000; ++n) {
    const double i = 30e-6 + 100e-9 * std::cos(2 * kPi * 11000.0 * n / kFs);
    const int32_t y = tia.process(pa(i));
    if (n >= 12000) peak = std::max(peak, y < 0 ? -y : y);
  }
  EXPECT_EQ(peak, 0);
}

// A current swing far beyond the rails: the TIA clips at -rail, the coupling settles to 0; the
// swing to +1 mA moves the TIA by 2 rails, the coupled node jumps past +rail and is clamped there;
// the swing back is clamped at -rail.
TEST(TiaTest, OutputClipsAtTheRails) {
  Tia tia(TiaParams{});
  const int32_t rail = hc::q27_from_volts(2.4);
  int32_t hi = 0, lo = 0;
  for (int n = 0; n < 16000; ++n) tia.process(pa(-1e-3));
  for (int n = 0; n < 16000; ++n) hi = std::max(hi, tia.process(pa(1e-3)));
  for (int n = 0; n < 16000; ++n) lo = std::min(lo, tia.process(pa(-1e-3)));
  EXPECT_EQ(hi, rail);
  EXPECT_EQ(lo, -rail);
}

// The integer block against its double twin (same design, unquantised coefficients) on a
// multi-tone photocurrent with 3 uA ambient. Measured 145 dB; bound 130 dB.
TEST(TiaTest, AgreesWithDoubleTwinAbove130dBSnr) {
  Tia tia(TiaParams{});
  TiaRef ref(TiaParams{});
  double ps = 0.0, pe = 0.0;
  for (size_t n = 0; n < 40000; ++n) {
    const int32_t i = static_cast<int32_t>(std::llround(multitone_pa(n)));
    const double yi = hc::volts_from_q27(tia.process(i));
    const double yr = ref.process(static_cast<double>(i));
    if (n < 8000) continue;  // the 3 uA step's coupling transient is part of neither
    ps += yr * yr;
    pe += (yi - yr) * (yi - yr);
  }
  const double snr = 10.0 * std::log10(ps / pe);
  std::printf("SNR vs twin %.1f dB\n", snr);
  EXPECT_GT(snr, 130.0);
}

TEST(TiaTest, BadParametersThrowNamingTheParameter) {
  auto msg = [](TiaParams p) {
    try {
      Tia t(p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  TiaParams p;
  p.rf_ohm = -1.0;
  EXPECT_NE(msg(p).find("tia.rf_ohm"), std::string::npos) << msg(p);
  p = TiaParams{};
  p.cf_farad = 0.0;
  EXPECT_NE(msg(p).find("tia.cf_farad"), std::string::npos) << msg(p);
  p = TiaParams{};
  p.hp_hz = 0.0;
  EXPECT_NE(msg(p).find("tia.hp_hz"), std::string::npos) << msg(p);
  p = TiaParams{};
  p.hp_hz = 50e3;
  EXPECT_NE(msg(p).find("tia.hp_hz"), std::string::npos) << msg(p);
  p = TiaParams{};
  p.rail_v = -2.4;
  EXPECT_NE(msg(p).find("tia.rail_v"), std::string::npos) << msg(p);
  p = TiaParams{};
  p.rf_ohm = 0.0;
  EXPECT_THROW(TiaRef r(p), std::invalid_argument);
}

// Other feedback networks keep the accuracy: 1 MOhm / 1 pF (same pole), 10 kOhm / 100 pF.
TEST(TiaTest, OtherGainsKeepTheAccuracy) {
  for (double rf : {10e3, 1e6}) {
    TiaParams p;
    p.rf_ohm = rf;
    p.cf_farad = 1e-6 / rf;
    const Tia tia(p);
    for (double f : kTestHz) {
      const auto h = d::tia_response(tia.coeffs(), f);
      EXPECT_LT(std::fabs(db_err(h, d::tia_analog(p, f))), 0.01) << rf << " " << f;
      EXPECT_LT(std::fabs(deg_err(h, d::tia_analog(p, f))), 0.05) << rf << " " << f;
    }
  }
}

// A fixed run gives the same digest on every rerun; the digest covers the whole state.
TEST(TiaTest, RunIsDeterministicAndDigestCoversState) {
  auto run = [](Tia& t) {
    hc::Digest d;
    for (size_t n = 0; n < 4000; ++n) {
      d.i32(t.process(static_cast<int32_t>(std::llround(multitone_pa(n)))));
    }
    t.digest(d);
    return d.value();
  };
  Tia a(TiaParams{}), b(TiaParams{});
  hc::Digest fresh;
  a.digest(fresh);
  const uint64_t ra = run(a);
  EXPECT_EQ(ra, run(b));
  hc::Digest after;
  a.digest(after);
  EXPECT_NE(fresh.value(), after.value());
  a.reset();
  hc::Digest again;
  a.digest(again);
  EXPECT_EQ(fresh.value(), again.value());
  EXPECT_EQ(run(a), ra);
}
