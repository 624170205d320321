// The whole chain: twin agreement, carrier crosstalk, lock behaviour, determinism.
#include "dsp/chain.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dsp/chain_ref.hpp"

using namespace hc;

namespace {

// Envelope with LED c at env_pa[c] on every photodiode (slightly unequal, as off-axis).
PointSource constant_source(int32_t env0, int32_t env1, int32_t ambient = 500000) {
  return [=](uint64_t) {
    SynthesisPoint pt{};
    for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
      pt.env[pd][0] = env0 == 0 ? 0 : env0 + 5000 * pd;
      pt.env[pd][1] = env1 == 0 ? 0 : env1 + 5000 * pd;
      pt.ambient[pd] = ambient;
    }
    return pt;
  };
}

ChainParams quiet(ChainParams p) {
  p.synth.noise.enabled = false;
  p.synth.flicker = FlickerParams::off();
  return p;
}

// Lock-in voltage (V) at every conversion of channel ch over frames [from, to).
std::vector<double> channel_volts(const ChainParams& p, const PointSource& src, int ch, int from,
                                  int to) {
  Chain chain(p);
  ChainFrame f;
  std::vector<double> v;
  for (int k = 0; k < to; ++k) {
    chain.run_frame(src, f);
    if (k < from) continue;
    for (const ChainConversion& c : f.conversions) {
      if (c.channel == ch) v.push_back(volts_from_q27(c.v_q27));
    }
  }
  return v;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

// Crosstalk of LED `other` into carrier `victim`'s channels, dB: rms change of the victim's
// lock-in output when the other LED is lit at the same amplitude, over the victim's output.
double crosstalk_db(ChainParams p, int victim, double offset_ppm) {
  p.synth.led[0].freq_mhz =
      static_cast<uint64_t>(p.nominal_hz[0] * 1000.0 * (1 + offset_ppm * 1e-6));
  p.synth.led[1].freq_mhz =
      static_cast<uint64_t>(p.nominal_hz[1] * 1000.0 * (1 - offset_ppm * 1e-6));
  const int32_t amp = 100000;  // 100 nA: ~2 V at the ADC
  const PointSource alone = victim == 0 ? constant_source(amp, 0) : constant_source(0, amp);
  const PointSource both = constant_source(amp, amp);
  double worst = -300;
  for (int pd = 0; pd < kNumPhotodiodes; ++pd) {
    const int ch = channel_of(victim, pd);
    const auto a = channel_volts(p, alone, ch, 20, 50);
    const auto b = channel_volts(p, both, ch, 20, 50);
    double d2 = 0;
    for (size_t i = 0; i < a.size(); ++i) d2 += (b[i] - a[i]) * (b[i] - a[i]);
    const double db = 20 * std::log10(std::sqrt(d2 / double(a.size())) / mean(a));
    worst = std::max(worst, db);
  }
  return worst;
}

}  // namespace

TEST(ChainTest, LitLedsLockWithin20msAndADarkLedNeverLocks) {
  ChainParams p = ChainParams::xy_table();  // 11 kHz LED dark, 17 kHz lit
  Chain chain(p);
  ChainFrame f;
  const PointSource src = constant_source(0, 100000);
  for (int k = 0; k < 30; ++k) {
    chain.run_frame(src, f);
    if (k >= 1) {  // by the end of frame 1 = 20 ms
      EXPECT_TRUE(f.locked[1]) << "17 kHz PLL unlocked in frame " << k;
    }
    EXPECT_FALSE(f.locked[0]) << "11 kHz PLL locked on a dark LED in frame " << k;
  }
}

TEST(ChainTest, BitExactChainAgreesWithDoubleTwinWithin1Lsb) {
  // Both noise-free: the difference left is fixed-point rounding, and a lock-in output that
  // lies within rounding of an ADC transition may land on either side (1 LSB).
  ChainParams p = quiet(ChainParams::robot());
  p.synth.led[0].freq_mhz += 20000;
  p.synth.led[1].freq_mhz -= 33000;
  Chain chain(p);
  ChainRef twin(p);
  const PointSource src = constant_source(90000, 70000);
  ChainFrame f;
  ChainRefFrame r;
  size_t n = 0, same = 0;
  double max_dv = 0;
  for (int k = 0; k < 40; ++k) {
    chain.run_frame(src, f);
    twin.run_frame(src, r);
    ASSERT_EQ(f.conversions.size(), r.conversions.size());
    if (k < 5) continue;  // both locked from here (20 ms)
    for (size_t i = 0; i < f.conversions.size(); ++i) {
      ASSERT_EQ(f.conversions[i].sample, r.conversions[i].sample);
      EXPECT_LE(std::abs(int(f.conversions[i].code) - r.conversions[i].code), 1);
      same += (f.conversions[i].code == r.conversions[i].code);
      max_dv =
          std::max(max_dv, std::fabs(volts_from_q27(f.conversions[i].v_q27) - r.conversions[i].v));
      ++n;
    }
  }
  // Lock-in voltages agree to well under an LSB (4.9 mV): the bound is 1/10 LSB.
  EXPECT_LT(max_dv, 0.49e-3);
  EXPECT_GT(double(same) / double(n), 0.9);
  RecordProperty("identical_codes_percent", std::to_string(100.0 * double(same) / double(n)));
  RecordProperty("max_lockin_diff_uV", std::to_string(max_dv * 1e6));
}

TEST(ChainTest, CrosstalkBetween5And11kHzChannelsBelowMinus40dB) {
  for (double ppm : {0.0, 3000.0}) {
    const double db5 = crosstalk_db(quiet(ChainParams::robot()), 0, ppm);
    const double db11 = crosstalk_db(quiet(ChainParams::robot()), 1, ppm);
    EXPECT_LT(db5, -40.0) << "11 kHz LED into the 5 kHz channels, offset " << ppm << " ppm";
    EXPECT_LT(db11, -40.0) << "5 kHz LED into the 11 kHz channels, offset " << ppm << " ppm";
    RecordProperty("xtalk_11_into_5_dB_" + std::to_string(int(ppm)), std::to_string(db5));
    RecordProperty("xtalk_5_into_11_dB_" + std::to_string(int(ppm)), std::to_string(db11));
    std::printf(
        "robot, LED offsets %.0f ppm: 11 kHz into 5 kHz %.1f dB, 5 kHz into 11 kHz %.1f dB\n", ppm,
        db5, db11);
  }
}

TEST(ChainTest, CrosstalkBetween11And17kHzChannelsBelowMinus40dB) {
  for (double ppm : {0.0, 3000.0}) {
    const double db11 = crosstalk_db(quiet(ChainParams::xy_table()), 0, ppm);
    const double db17 = crosstalk_db(quiet(ChainParams::xy_table()), 1, ppm);
    EXPECT_LT(db11, -40.0) << "17 kHz LED into the 11 kHz channels, offset " << ppm << " ppm";
    EXPECT_LT(db17, -40.0) << "11 kHz LED into the 17 kHz channels, offset " << ppm << " ppm";
    RecordProperty("xtalk_17_into_11_dB_" + std::to_string(int(ppm)), std::to_string(db11));
    RecordProperty("xtalk_11_into_17_dB_" + std::to_string(int(ppm)), std::to_string(db17));
    std::printf(
        "xy board, LED offsets %.0f ppm: 17 kHz into 11 kHz %.1f dB, 11 kHz into 17 kHz %.1f dB\n",
        ppm, db11, db17);
  }
}

TEST(ChainTest, SameInputsGiveTheSameDigestAndAnotherSeedDoesNot) {
  auto run = [](uint64_t seed) {
    ChainParams p = ChainParams::robot();
    p.synth.noise.seed = seed;
    p.synth.ballast = BallastParams::fluorescent();
    Chain chain(p);
    ChainFrame f;
    const PointSource src = constant_source(80000, 60000);
    Digest d;
    for (int k = 0; k < 5; ++k) {
      chain.run_frame(src, f);
      for (const ChainConversion& c : f.conversions) d.u32(c.code);
      d.u64(f.state_digest);
    }
    return d.value();
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

TEST(ChainTest, ResetRestartsTheSameSequence) {
  ChainParams p = ChainParams::robot();
  Chain chain(p);
  ChainFrame f;
  const PointSource src = constant_source(80000, 60000);
  chain.run_frame(src, f);
  chain.run_frame(src, f);
  const uint64_t d2 = f.state_digest;
  chain.reset();
  chain.run_frame(src, f);
  chain.run_frame(src, f);
  EXPECT_EQ(f.state_digest, d2);
}
