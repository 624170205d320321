#include "dsp/bandpass.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "dsp/bandpass_ref.hpp"
#include "dsp/digest.hpp"
#include "dsp/units.hpp"
#include "tests/common/response.hpp"

using hc::Bandpass;
using hc::BandpassParams;
using hc::BandpassRef;
namespace d = hc::afe_design;

namespace {

using hc::test::db_err;
using hc::test::deg_err;
using hc::test::kPi;
using hc::test::kTestHz;
using hc::test::sine_fit;
const double kFs = hc::test::kFsHz;

const double kCarriers[] = {5000.0, 11000.0, 17000.0};

BandpassParams at(double f0) {
  BandpassParams p;
  p.f0_hz = f0;
  return p;
}

// A multi-tone test signal inside the rails: flicker, the three carriers, the ballast.
double multitone(size_t n) {
  const double t = static_cast<double>(n) / kFs;
  return 0.3 * std::sin(2 * kPi * 100.0 * t) + 0.05 * std::sin(2 * kPi * 5000.0 * t + 0.3) +
         0.05 * std::sin(2 * kPi * 11000.0 * t + 1.1) +
         0.05 * std::sin(2 * kPi * 17000.0 * t + 2.0) + 0.3 * std::sin(2 * kPi * 40000.0 * t);
}

}  // namespace

// Acceptance (a): H(e^{jwT}) evaluated in double from the quantised integer coefficients matches
// the analog H(jw) within 0.1 dB and 1 deg at every test frequency, for every carrier. The
// design itself is ~10x better (docs/dsp/afe.md); the bound is the project's requirement.
TEST(BandpassTest, QuantisedResponseMatchesAnalogWithinTenthDbAndOneDegree) {
  for (double f0 : kCarriers) {
    const Bandpass bp(at(f0));
    for (double f : kTestHz) {
      const auto h = d::response(bp.coeffs(), f, kFs);
      const auto ref = d::bandpass_analog(bp.params(), f);
      std::printf("f0 %5.0f  f %5.0f  |H| %7.4f  err %+.4f dB %+.4f deg\n", f0, f, std::abs(ref),
                  db_err(h, ref), deg_err(h, ref));
      EXPECT_LT(std::fabs(db_err(h, ref)), 0.1) << f0 << " " << f;
      EXPECT_LT(std::fabs(deg_err(h, ref)), 1.0) << f0 << " " << f;
      // The design residual stated in docs/dsp/afe.md: 0.01 dB, 0.2 deg.
      EXPECT_LT(std::fabs(db_err(h, ref)), 0.01) << f0 << " " << f;
      EXPECT_LT(std::fabs(deg_err(h, ref)), 0.2) << f0 << " " << f;
    }
  }
}

// The plain bilinear transform (the design this replaces) misses the 40 kHz point: the test
// frequencies are demanding enough to tell the two apart.
TEST(BandpassTest, BilinearTransformWouldMissTheBallastFrequency) {
  const double w0 = 2 * kPi * 5000.0, q = 5.0, g = 10.0, k = 2 * kFs;
  const double den = k * k + k * w0 / q + w0 * w0;
  const std::vector<double> b = {g * k * w0 / q / den, 0.0, -g * k * w0 / q / den};
  const std::vector<double> a = {1.0, (2 * w0 * w0 - 2 * k * k) / den,
                                 (k * k - k * w0 / q + w0 * w0) / den};
  const auto h = d::response(b, a, 40000.0, kFs);
  EXPECT_GT(std::fabs(db_err(h, d::bandpass_analog(at(5000.0), 40000.0))), 0.25);
}

// Acceptance (b): the integer filter driven by a 0.2 V sine, 10 ms to settle (30 time constants
// Q/(pi f0) at 5 kHz), 20 ms fitted (two 100 Hz periods). Against the analog response: 0.1 dB /
// 1 deg plus a quantisation allowance of 0.001 dB / 0.01 deg (output rounding noise ~21 LSB rms
// against >= 8 mV = 1e6 LSB of signal). Against the quantised coefficients' own response:
// within that allowance alone, which checks that process() implements coeffs().
TEST(BandpassTest, SineResponseOfIntegerFilterMatchesAnalog) {
  const size_t settle = 4000, total = settle + 8000;
  for (double f0 : kCarriers) {
    Bandpass bp(at(f0));
    for (double f : kTestHz) {
      bp.reset();
      std::vector<double> y(total);
      for (size_t n = 0; n < total; ++n) {
        const double x = 0.2 * std::cos(2 * kPi * f * static_cast<double>(n) / kFs);
        y[n] = hc::volts_from_q27(bp.process(hc::q27_from_volts(x)));
      }
      const auto h = sine_fit(y, settle, f) / 0.2;
      const auto ref = d::bandpass_analog(bp.params(), f);
      const auto hq = d::response(bp.coeffs(), f, kFs);
      EXPECT_LT(std::fabs(db_err(h, ref)), 0.1 + 0.001) << f0 << " " << f;
      EXPECT_LT(std::fabs(deg_err(h, ref)), 1.0 + 0.01) << f0 << " " << f;
      EXPECT_LT(std::fabs(db_err(h, hq)), 0.001) << f0 << " " << f;
      EXPECT_LT(std::fabs(deg_err(h, hq)), 0.01) << f0 << " " << f;
    }
  }
}

// The integer block against its double twin on a multi-tone input (no clipping): the difference
// is coefficient quantisation plus output rounding. Measured 127 / 137 / 148 dB at
// 5 / 11 / 17 kHz; bound 120 dB.
TEST(BandpassTest, AgreesWithDoubleTwinAbove120dBSnr) {
  for (double f0 : kCarriers) {
    Bandpass bp(at(f0));
    BandpassRef ref(at(f0));
    double ps = 0.0, pe = 0.0;
    for (size_t n = 0; n < 40000; ++n) {
      const int32_t x = hc::q27_from_volts(multitone(n));
      const double yi = hc::volts_from_q27(bp.process(x));
      const double yr = ref.process(hc::volts_from_q27(x));
      ps += yr * yr;
      pe += (yi - yr) * (yi - yr);
    }
    const double snr = 10.0 * std::log10(ps / pe);
    std::printf("f0 %5.0f  SNR vs twin %.1f dB\n", f0, snr);
    EXPECT_GT(snr, 120.0) << f0;
  }
}

// A constant input is rejected exactly: the quantised numerator sums to zero, and with the error
// feedback of dsp/biquad.hpp the ringing decays to exactly 0 (without it: an 81 LSB limit cycle).
TEST(BandpassTest, RejectsDcToWithinRoundingFloor) {
  for (double f0 : kCarriers) {
    Bandpass bp(at(f0));
    int32_t peak = 0;
    for (size_t n = 0; n < 20000; ++n) {
      const int32_t y = bp.process(hc::q27_from_volts(1.0));
      if (n >= 16000) peak = std::max(peak, y < 0 ? -y : y);
    }
    const auto& c = bp.coeffs();
    EXPECT_EQ(int64_t{c.b0} + c.b1 + c.b2 + c.b3, 0);
    std::printf("f0 %5.0f  residual after 40 ms of 1 V DC: %d LSB\n", f0, peak);
    EXPECT_EQ(peak, 0);
  }
}

// Defaults keep the full Q2.29 coefficient format (dsp/biquad.hpp: sum|coeff| <= 2^31), and a
// gain so large that it would not fit lowers the shift instead of overflowing.
TEST(BandpassTest, CoefficientsAreQ2p29ForDefaultsAndShiftDownForHugeGain) {
  for (double f0 : kCarriers) EXPECT_EQ(Bandpass(at(f0)).coeffs().shift, 29u) << f0;
  BandpassParams p = at(17000.0);
  p.gain = 200.0;
  const Bandpass big(p);
  EXPECT_LT(big.coeffs().shift, 29u);
  const auto h = d::response(big.coeffs(), 17000.0, kFs);
  EXPECT_NEAR(std::abs(h), 200.0, 200.0 * 0.001);
}

// A carrier large enough to drive the output past the rails clips at exactly +-rail_v.
TEST(BandpassTest, OutputClipsAtTheRails) {
  Bandpass bp(at(11000.0));
  const int32_t rail = hc::q27_from_volts(2.4);
  int32_t hi = 0, lo = 0;
  for (size_t n = 0; n < 8000; ++n) {
    const double x = 1.0 * std::sin(2 * kPi * 11000.0 * static_cast<double>(n) / kFs);
    const int32_t y = bp.process(hc::q27_from_volts(x));
    hi = std::max(hi, y);
    lo = std::min(lo, y);
  }
  EXPECT_EQ(hi, rail);
  EXPECT_EQ(lo, -rail);
}

// At f0 the gain is G = 10 and the phase 0: a 0.1 V carrier gives 1 V in phase.
TEST(BandpassTest, CentreGainIsTenAndPhaseZeroAtTheCarrier) {
  for (double f0 : kCarriers) {
    Bandpass bp(at(f0));
    std::vector<double> y(12000);
    for (size_t n = 0; n < y.size(); ++n) {
      const double x = 0.1 * std::cos(2 * kPi * f0 * static_cast<double>(n) / kFs);
      y[n] = hc::volts_from_q27(bp.process(hc::q27_from_volts(x)));
    }
    const auto h = sine_fit(y, 4000, f0) / 0.1;
    EXPECT_NEAR(std::abs(h), 10.0, 10.0 * 0.001) << f0;    // 0.1 %: the design residual at f0
    EXPECT_NEAR(std::arg(h) * 180 / kPi, 0.0, 0.2) << f0;  // design residual 0.06-0.15 deg
  }
}

TEST(BandpassTest, BadParametersThrowNamingTheParameter) {
  auto msg = [](BandpassParams p) {
    try {
      Bandpass bp(p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  BandpassParams p = at(11000.0);
  p.f0_hz = 200000.0;
  EXPECT_NE(msg(p).find("bandpass.f0_hz"), std::string::npos) << msg(p);
  p = at(11000.0);
  p.f0_hz = 0.0;
  EXPECT_NE(msg(p).find("bandpass.f0_hz"), std::string::npos) << msg(p);
  p = at(11000.0);
  p.q = 0.0;
  EXPECT_NE(msg(p).find("bandpass.q"), std::string::npos) << msg(p);
  p = at(11000.0);
  p.gain = -1.0;
  EXPECT_NE(msg(p).find("bandpass.gain"), std::string::npos) << msg(p);
  p = at(11000.0);
  p.rail_v = 0.0;
  EXPECT_NE(msg(p).find("bandpass.rail_v"), std::string::npos) << msg(p);
  p = at(11000.0);
  p.q = -1.0;
  EXPECT_THROW(BandpassRef r(p), std::invalid_argument);
}

// A fixed run gives the same state digest on every rerun, and reset() returns to the start.
TEST(BandpassTest, RunIsDeterministicAndDigestCoversState) {
  auto run = [](Bandpass& bp) {
    hc::Digest d;
    for (size_t n = 0; n < 4000; ++n) {
      d.i32(bp.process(hc::q27_from_volts(multitone(n))));
    }
    bp.digest(d);
    return d.value();
  };
  Bandpass a(at(17000.0)), b(at(17000.0));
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
