// Specifications of the firmware core's frame pipeline (firmware/core/frame_pipeline.hpp):
// exact integer outputs for hand-computed frames, agreement with the double twin
// (dsp/estimator_ref.hpp) within stated LSB bounds, and overflow-free worst cases.
#include "firmware/core/frame_pipeline.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "dsp/adc.hpp"
#include "dsp/estimator_ref.hpp"
#include "dsp/prng.hpp"

namespace {

using namespace hc::fw;
namespace est = hc::est;

__extension__ typedef __int128 i128;

const int32_t kQ24One = INT32_C(1) << 24;

// A frame of `count` conversions per channel; carrier k's photodiodes get codes[k][pd].
FrameAccumulator frame_of(const uint16_t codes[kCarriers][kPhotodiodes], int count = 10) {
  FrameAccumulator acc;
  for (int r = 0; r < count; ++r) {
    for (uint8_t k = 0; k < kCarriers; ++k) {
      for (uint8_t pd = 0; pd < kPhotodiodes; ++pd) {
        acc.add(static_cast<uint8_t>(kPhotodiodes * k + pd), codes[k][pd]);
      }
    }
  }
  return acc;
}

FrameAccumulator uniform_frame(uint16_t l, uint16_t r, uint16_t m) {
  const uint16_t codes[kCarriers][kPhotodiodes] = {{l, r, m}, {l, r, m}};
  return frame_of(codes);
}

const bool kLocked[kCarriers] = {true, true};

est::AxisCoeffsRef ref_of(const AxisCoeffs& a) {
  est::AxisCoeffsRef r;
  r.a1 = est::coeff_from_q24(a.a1);
  r.a2 = est::coeff_from_q24(a.a2);
  r.a3 = est::coeff_from_q24(a.a3);
  r.a4 = est::coeff_from_q24(a.a4);
  r.b = est::coeff_from_q24(a.b);
  return r;
}

TEST(FramePipelineTest, EqualCodesGiveZeroRatios) {
  const PipelineConfig cfg = default_config();
  FrameOutput out;
  process_frame(cfg, uniform_frame(500, 500, 500), kLocked, 0u, out);
  for (const CarrierOutput& c : out.carrier) {
    EXPECT_EQ(c.s_phi_q29, 0);
    EXPECT_EQ(c.s_psi_q29, 0);
    EXPECT_EQ(c.x_um, 0);
    EXPECT_EQ(c.y_um, 0);
    EXPECT_EQ(c.flags, 0);
  }
}

TEST(FramePipelineTest, KnownRatiosAreRoundedExactly) {
  // S_l = 3000, S_r = 5000, S_m = 7000: S_phi = 2000/8000 = 1/4 exactly;
  // S_psi = (14000 - 8000)/(14000 + 8000) = 3/11 -> round(3/11 2^29) = 146419340.
  const PipelineConfig cfg = default_config();  // r_phi = S_phi, r_psi = S_psi, Z = 1.5 m
  FrameOutput out;
  process_frame(cfg, uniform_frame(300, 500, 700), kLocked, 0u, out);
  const CarrierOutput& c = out.carrier[0];
  EXPECT_EQ(c.s_phi_q29, INT32_C(1) << 27);
  EXPECT_EQ(c.s_psi_q29, 146419340);
  EXPECT_EQ(c.r_phi_q29, INT64_C(1) << 27);
  EXPECT_EQ(c.r_psi_q29, 146419340);
  EXPECT_EQ(c.xs_um, -375000);  // -1/4 x 1.5 m
  EXPECT_EQ(c.ys_um, -409091);  // -146419340 x 1.5e6 / 2^29 = -409090.91
  EXPECT_EQ(c.x_um, -375000);   // heading 0: no rotation
  EXPECT_EQ(c.y_um, -409091);
  EXPECT_EQ(c.flags, 0);
}

TEST(FramePipelineTest, NegativeRatiosRoundAwayFromZeroSymmetrically) {
  const PipelineConfig cfg = default_config();
  FrameOutput a, b;
  process_frame(cfg, uniform_frame(500, 300, 700), kLocked, 0u, a);
  process_frame(cfg, uniform_frame(300, 500, 700), kLocked, 0u, b);
  EXPECT_EQ(a.carrier[0].s_phi_q29, -b.carrier[0].s_phi_q29);
  EXPECT_EQ(ratio_q29(-3, 11), -ratio_q29(3, 11));
  EXPECT_EQ(ratio_q29(1, 3), 178956971);  // 2^29 / 3 = 178956970.67
  EXPECT_EQ(ratio_q29(7, 7), INT32_C(1) << 29);
  EXPECT_EQ(ratio_q29(-7, 7), -(INT32_C(1) << 29));
}

TEST(FramePipelineTest, Eq1PolynomialUsesAllFiveCoefficients) {
  // S_phi = 1/4, S_psi = 3/11 (as above). phi axis: 2 S_phi^2 - S_phi + 0.5 S_psi^2 + 0.25 S_psi
  // + 0.125, every coefficient exact in Q24.
  PipelineConfig cfg = default_config();
  const AxisCoeffs phi = {2 * kQ24One, -kQ24One, kQ24One / 2, kQ24One / 4, kQ24One / 8};
  cfg.cal[0].phi = phi;
  FrameOutput out;
  process_frame(cfg, uniform_frame(300, 500, 700), kLocked, 0u, out);
  const i128 s_phi = INT64_C(1) << 27;
  const i128 s_psi = 146419340;
  const i128 sphi2 = (s_phi * s_phi + (INT64_C(1) << 28)) >> 29;
  const i128 spsi2 = (s_psi * s_psi + (INT64_C(1) << 28)) >> 29;
  const i128 acc =
      phi.a1 * sphi2 + phi.a2 * s_phi + phi.a3 * spsi2 + phi.a4 * s_psi + (i128)phi.b * (1 << 29);
  const int64_t r = static_cast<int64_t>((acc + (1 << 23)) >> 24);
  EXPECT_EQ(out.carrier[0].r_phi_q29, r);
  EXPECT_EQ(out.carrier[0].xs_um,
            static_cast<int32_t>(((i128)(-r) * 1500000 + (INT64_C(1) << 28)) >> 29));
}

TEST(FramePipelineTest, SaturatedCodeFlagsOnlyItsCarrier) {
  const PipelineConfig cfg = default_config();
  FrameAccumulator acc = uniform_frame(500, 500, 500);
  acc.add(kPhotodiodes * 1 + kPhM, 1023);  // an 11th conversion on carrier 1's Ph_m
  FrameOutput out;
  process_frame(cfg, acc, kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].flags, 0);
  EXPECT_EQ(out.carrier[1].flags, kFlagSaturated | kFlagBadCount);

  PipelineConfig low = default_config();
  low.sat_code = 1000;
  process_frame(low, uniform_frame(1000, 10, 10), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].flags, kFlagSaturated);
  process_frame(low, uniform_frame(999, 10, 10), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].flags, 0);
}

TEST(FramePipelineTest, WeakSignalBelowMinSumIsFlagged) {
  PipelineConfig cfg = default_config();
  cfg.min_sum = 100;
  FrameOutput out;
  // S_l + S_r = 40 + 50 = 90 < 100.
  process_frame(cfg, uniform_frame(4, 5, 30), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].flags, kFlagWeak);
  // S_l + S_r = 100, 2 S_m + S_l + S_r = 200: exactly at the threshold is not weak.
  process_frame(cfg, uniform_frame(5, 5, 5), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].flags, 0);
  // S_psi's denominator: 2 x 0 + 100 = 100 < 200.
  process_frame(cfg, uniform_frame(5, 5, 0), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].flags, kFlagWeak);
}

TEST(FramePipelineTest, UnlockedPllIsFlaggedPerCarrier) {
  const PipelineConfig cfg = default_config();
  const bool locked[kCarriers] = {true, false};
  FrameOutput out;
  process_frame(cfg, uniform_frame(500, 500, 500), locked, 0u, out);
  EXPECT_EQ(out.carrier[0].flags, 0);
  EXPECT_EQ(out.carrier[1].flags, kFlagUnlocked);
}

TEST(FramePipelineTest, AllZeroCodesGiveZeroRatiosAndFlags) {
  const PipelineConfig cfg = default_config();
  FrameOutput out;
  process_frame(cfg, uniform_frame(0, 0, 0), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].s_phi_q29, 0);
  EXPECT_EQ(out.carrier[0].s_psi_q29, 0);
  EXPECT_EQ(out.carrier[0].x_um, 0);
  EXPECT_EQ(out.carrier[0].flags, kFlagWeak | kFlagZeroSum);
}

TEST(FramePipelineTest, OneDarkChannelGivesFullScaleRatio) {
  const PipelineConfig cfg = default_config();
  FrameOutput out;
  process_frame(cfg, uniform_frame(0, 400, 400), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].s_phi_q29, kRatioOne);  // (S_r - 0)/(S_r + 0) = 1
  EXPECT_EQ(out.carrier[0].s_psi_q29, ratio_q29(4000, 12000));
  EXPECT_EQ(out.carrier[0].xs_um, -1500000);
  process_frame(cfg, uniform_frame(400, 400, 0), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].s_psi_q29, -kRatioOne);
}

TEST(FramePipelineTest, MissingConversionsAreFlagged) {
  const PipelineConfig cfg = default_config();
  const uint16_t codes[kCarriers][kPhotodiodes] = {{500, 500, 500}, {500, 500, 500}};
  FrameOutput out;
  process_frame(cfg, frame_of(codes, 9), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].flags, kFlagBadCount);
  PipelineConfig any = cfg;
  any.expected_count = 0;
  process_frame(any, frame_of(codes, 9), kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].flags, 0);
}

TEST(FramePipelineTest, AccumulatorStopsSummingAt64Conversions) {
  FrameAccumulator acc;
  for (int i = 0; i < 70; ++i) acc.add(0, 1023);
  acc.add(0, 2000);  // out-of-range code: counted as saturated, summed as 1023 (but past 64)
  acc.add(9, 5);     // no such channel: ignored
  EXPECT_EQ(acc.sum[0], 64 * 1023);
  EXPECT_EQ(acc.count[0], 71);
  EXPECT_EQ(acc.max_code[0], 2000);
}

TEST(FramePipelineTest, AdcScheduleFrameMeetsExpectedCount) {
  // The default multiplexer schedule (dsp/adc.hpp) converts every channel 10 times per frame:
  // fed in its time order, the frame equals the hand-built one and raises no flag.
  const hc::AdcSchedule schedule{hc::AdcScheduleParams{}};
  const uint16_t codes[kChannels] = {300, 500, 700, 120, 80, 95};
  FrameAccumulator acc;
  for (const hc::AdcSampleInstant& c : schedule.frame()) {
    acc.add(static_cast<uint8_t>(c.channel), codes[c.channel]);
  }
  const uint16_t grid[kCarriers][kPhotodiodes] = {{300, 500, 700}, {120, 80, 95}};
  const FrameAccumulator ref = frame_of(grid);
  for (uint8_t ch = 0; ch < kChannels; ++ch) {
    EXPECT_EQ(acc.count[ch], 10);
    EXPECT_EQ(acc.sum[ch], ref.sum[ch]);
  }
  FrameOutput out;
  process_frame(default_config(), acc, kLocked, 0u, out);
  EXPECT_EQ(out.carrier[0].s_phi_q29, INT32_C(1) << 27);
  EXPECT_EQ(out.carrier[0].flags, 0);
  EXPECT_EQ(out.carrier[1].s_phi_q29, ratio_q29(-400, 2000));
  EXPECT_EQ(out.carrier[1].flags, 0);
}

TEST(FramePipelineTest, QuarterTurnHeadingRotatesExactly) {
  // Eq. 19 with psi = 90 deg: (x, y) = (-y_s, x_s); sin and cos are exact at the quadrants.
  EXPECT_EQ(sin_q30(0u), 0);
  EXPECT_EQ(cos_q30(0u), kTrigOne);
  EXPECT_EQ(sin_q30(UINT32_C(0x40000000)), kTrigOne);
  EXPECT_EQ(cos_q30(UINT32_C(0x40000000)), 0);
  EXPECT_EQ(sin_q30(UINT32_C(0x80000000)), 0);
  EXPECT_EQ(sin_q30(UINT32_C(0xC0000000)), -kTrigOne);
  const PipelineConfig cfg = default_config();
  FrameOutput out;
  process_frame(cfg, uniform_frame(300, 500, 700), kLocked, UINT32_C(0x40000000), out);
  EXPECT_EQ(out.carrier[0].x_um, 409091);
  EXPECT_EQ(out.carrier[0].y_um, -375000);
}

TEST(FramePipelineTest, SineWithinFourLsbOfQ30) {
  // Bound: Taylor truncation 6.7e-10 (0.7 LSB) + coefficient rounding (<= 3.5 x 0.5 LSB) + seven
  // Horner roundings (< 1 LSB total after the shrinking factors u^2 <= 1): < 4 LSB.
  int64_t worst = 0;
  for (uint64_t t = 0; t < (UINT64_C(1) << 32); t += 104729u * 13u) {
    const uint32_t turns = static_cast<uint32_t>(t);
    const double ideal = std::sin(est::heading_rad_from_turns(turns)) * 1073741824.0;
    const int64_t e = std::llabs(static_cast<int64_t>(std::llround(ideal)) - sin_q30(turns));
    if (e > worst) worst = e;
  }
  EXPECT_LE(worst, 4);
}

TEST(FramePipelineTest, MagnitudeHornerEqualsSignedHorner) {
  // The AVR sine's algorithm (unsigned steps with a sign-dependent rounding bias) against the
  // signed Horner of the contract: every 4099th input and the neighbourhood of each quadrant
  // edge (the exhaustive 2^32 run was done once; this keeps the identity under test).
  uint64_t mismatches = 0;
  for (uint64_t t = 0; t < (UINT64_C(1) << 32); t += 4099u) {
    const uint32_t turns = static_cast<uint32_t>(t);
    if (sin_q30_magnitudes(turns) != sin_q30_generic(turns)) ++mismatches;
  }
  for (uint32_t q = 0; q < 4; ++q) {
    for (int32_t d = -300; d <= 300; ++d) {
      const uint32_t turns = (q << 30) + static_cast<uint32_t>(d);
      if (sin_q30_magnitudes(turns) != sin_q30_generic(turns)) ++mismatches;
    }
  }
  EXPECT_EQ(mismatches, 0u);
}

TEST(FramePipelineTest, MatchesDoubleTwinWithinStatedBounds) {
  // Bounds, from the contract: S is rounded once (<= 0.5 LSB Q29; the twin's double error is
  // ~1e-16). X_s, Y_s: the Q29 rounding of S, S^2 and r (<= (sum|a| + 1) LSB of r, i.e. < 1e-6
  // um at 1.5 m for these coefficients) plus the final 0.5 um rounding: < 0.6 um. x, y after
  // Eq. 19: 0.5 um input rounding times |cos| + |sin| <= sqrt(2), trig error 4e-9 x 3e6 um, and
  // the output's 0.5 um rounding: < 1.3 um. Asserted: 1 LSB of Q29 for S, 1 um and 2 um.
  hc::prng::Xoshiro256ss rng(20170001u, 0u);
  for (int i = 0; i < 20000; ++i) {
    PipelineConfig cfg = default_config();
    const AxisCoeffs phi = {static_cast<int32_t>(rng.next() % (2u * kQ24One)) - kQ24One,
                            static_cast<int32_t>(rng.next() % (4u * kQ24One)) - 2 * kQ24One,
                            static_cast<int32_t>(rng.next() % (2u * kQ24One)) - kQ24One,
                            static_cast<int32_t>(rng.next() % (kQ24One)) - kQ24One / 2,
                            static_cast<int32_t>(rng.next() % (kQ24One / 4)) - kQ24One / 8};
    const AxisCoeffs psi = {phi.a3, phi.a4, phi.a1, phi.a2, -phi.b};
    cfg.cal[0].phi = phi;
    cfg.cal[0].psi = psi;
    cfg.z_um = 1000000 + static_cast<int32_t>(rng.next() % 2000000u);
    const uint16_t l = static_cast<uint16_t>(rng.next() % 1024u);
    const uint16_t r = static_cast<uint16_t>(rng.next() % 1024u);
    const uint16_t m = static_cast<uint16_t>(rng.next() % 1024u);
    const uint32_t heading = static_cast<uint32_t>(rng.next());
    FrameOutput out;
    process_frame(cfg, uniform_frame(l, r, m), kLocked, heading, out);
    est::EstimatorRefConfig rc;
    rc.phi = ref_of(phi);
    rc.psi = ref_of(psi);
    rc.z_um = cfg.z_um;
    const est::EstimateRef e =
        est::estimate(rc, 10.0 * l, 10.0 * r, 10.0 * m, est::heading_rad_from_turns(heading));
    const CarrierOutput& c = out.carrier[0];
    ASSERT_LE(std::fabs(c.s_phi_q29 - e.s_phi * kRatioOne), 1.0) << i;
    ASSERT_LE(std::fabs(c.s_psi_q29 - e.s_psi * kRatioOne), 1.0) << i;
    ASSERT_LE(std::fabs(c.xs_um - e.xs_um), 1.0) << i;
    ASSERT_LE(std::fabs(c.ys_um - e.ys_um), 1.0) << i;
    ASSERT_LE(std::fabs(c.x_um - e.x_um), 2.0) << i;
    ASSERT_LE(std::fabs(c.y_um - e.y_um), 2.0) << i;
    ASSERT_EQ(c.flags & kFlagOverflow, 0) << i;
  }
}

TEST(FramePipelineTest, WorstCaseInputsNeverOverflow) {
  // Extreme int32 coefficients and every extreme frame: Eq. 1's accumulator matches the exact
  // 128-bit value (so no int64 wrap), and saturation of X, Y is reported, never wrapped.
  const int32_t ext[3] = {INT32_MIN, INT32_MAX, 0};
  const uint16_t frames[6][3] = {{1023, 1023, 1023}, {0, 0, 0},       {0, 1023, 1023},
                                 {1023, 0, 1023},    {1023, 1023, 0}, {0, 0, 1023}};
  for (const auto& f : frames) {
    const FrameAccumulator acc = uniform_frame(f[0], f[1], f[2]);
    for (int32_t a : ext) {
      for (int32_t b : ext) {
        PipelineConfig cfg = default_config();
        const AxisCoeffs ax = {a, a, a, a, b};
        const AxisCoeffs ay = {a, b, a, b, b};
        cfg.cal[0].phi = ax;
        cfg.cal[0].psi = ay;
        cfg.z_um = INT32_MAX;
        FrameOutput out;
        process_frame(cfg, acc, kLocked, UINT32_C(0x20000000), out);
        const CarrierOutput& c = out.carrier[0];
        const i128 sp = c.s_phi_q29, ss = c.s_psi_q29;
        const i128 sp2 = (sp * sp + (1 << 28)) >> 29, ss2 = (ss * ss + (1 << 28)) >> 29;
        const i128 accx =
            (i128)a * sp2 + (i128)a * sp + (i128)a * ss2 + (i128)a * ss + (i128)b * (1 << 29);
        EXPECT_EQ((i128)c.r_phi_q29, (accx + (1 << 23)) >> 24);
        const i128 xs = ((i128)(-c.r_phi_q29) * INT32_MAX + (INT64_C(1) << 28)) >> 29;
        const bool fits = xs >= INT32_MIN && xs <= INT32_MAX;
        EXPECT_EQ((i128)c.xs_um, fits ? xs : (xs > 0 ? (i128)INT32_MAX : (i128)INT32_MIN));
        if (!fits) {
          EXPECT_NE(c.flags & kFlagOverflow, 0);
        }
      }
    }
  }
}

TEST(FramePipelineTest, ConfigCheckRejectsOverflowingCoefficients) {
  int64_t raw[kCoeffsPerCarrier * kCarriers] = {};
  uint8_t bad = 0xFF;
  EXPECT_EQ(check_coefficients(raw, 20, &bad), kCheckOk);
  raw[13] = est::coeff_raw_q24(128.0);  // 2^31: one past Q7.24's range
  raw[17] = est::coeff_raw_q24(-300.0);
  EXPECT_EQ(check_coefficients(raw, 20, &bad), kCheckCoeffOverflow);
  EXPECT_EQ(bad, 13);
  raw[13] = est::coeff_raw_q24(-128.0);  // exactly INT32_MIN: representable
  raw[17] = est::coeff_raw_q24(127.99999994);
  EXPECT_EQ(check_coefficients(raw, 20, &bad), kCheckOk);
  raw[3] = est::coeff_raw_q24(std::nan(""));
  EXPECT_EQ(check_coefficients(raw, 20, &bad), kCheckCoeffOverflow);
  EXPECT_EQ(bad, 3);
  int32_t q = 7;
  EXPECT_EQ(coeff_from_raw_q24(INT64_C(1) << 31, &q), kCheckCoeffOverflow);
  EXPECT_EQ(q, 7);
}

TEST(FramePipelineTest, ConfigCheckProvesOutputCannotSaturate) {
  PipelineConfig cfg = default_config();
  uint8_t bad = 0xFF;
  EXPECT_EQ(check_config(cfg, &bad), kCheckOk);
  // Z = 10 m: |x| + |y| <= (B_phi + B_psi) Z must stay below 2147.48 m, B <= 214.7; five
  // coefficients at the top of Q7.24 give B_phi = 640.
  const AxisCoeffs big = {INT32_MAX, INT32_MAX, INT32_MAX, INT32_MAX, INT32_MAX};
  cfg.cal[1].phi = big;
  cfg.z_um = 10000000;
  EXPECT_EQ(check_config(cfg, &bad), kCheckOutputOverflow);
  EXPECT_EQ(bad, 1);
  cfg = default_config();
  cfg.z_um = 0;
  EXPECT_EQ(check_config(cfg, &bad), kCheckBadHeight);
  cfg = default_config();
  cfg.sat_code = 0;
  EXPECT_EQ(check_config(cfg, &bad), kCheckBadSatCode);
  cfg = default_config();
  cfg.expected_count = 65;
  EXPECT_EQ(check_config(cfg, &bad), kCheckBadCount);
  // The largest accepted bound at Z = 2147 m really does not saturate (all codes on one side).
  cfg = default_config();
  cfg.z_um = 2000000000;  // 2 km
  const AxisCoeffs half = {0, kQ24One / 2, 0, kQ24One / 2, 0};
  cfg.cal[0].phi = half;
  cfg.cal[0].psi = half;  // B_phi + B_psi = 2: 4000 m > 2147 m
  cfg.cal[1].phi = half;
  cfg.cal[1].psi = half;
  EXPECT_EQ(check_config(cfg, &bad), kCheckOutputOverflow);
  const AxisCoeffs quarter = {0, kQ24One / 4, 0, kQ24One / 4, 0};
  for (CarrierCalibration& k : cfg.cal) {
    k.phi = quarter;
    k.psi = quarter;  // B = 1: 2000 m
  }
  EXPECT_EQ(check_config(cfg, &bad), kCheckOk);
  for (uint32_t h = 0; h < 8; ++h) {
    FrameOutput out;
    process_frame(cfg, uniform_frame(0, 1023, 1023), kLocked, h * UINT32_C(0x20000000), out);
    EXPECT_EQ(out.carrier[0].flags & kFlagOverflow, 0) << h;
  }
}

// ---------------------------------------------------------------------------------------------
// The double twin's geometry
// ---------------------------------------------------------------------------------------------

TEST(EstimatorRefTest, AxesAreSixtyDegreesApartAndTiltedFromBoresight) {
  for (int i = 0; i < 3; ++i) {
    const est::Vec3 a = est::hypercube_axis(i);
    EXPECT_NEAR(a.z, std::sqrt(2.0 / 3.0), 1e-15);
    for (int j = i + 1; j < 3; ++j) {
      const est::Vec3 b = est::hypercube_axis(j);
      EXPECT_NEAR(a.x * b.x + a.y * b.y + a.z * b.z, 0.5, 1e-15);
    }
  }
}

TEST(EstimatorRefTest, InversionRecoversKnownDirections) {
  hc::prng::Xoshiro256ss rng(42u, 1u);
  int tested = 0;
  for (int i = 0; i < 20000; ++i) {
    est::Vec3 u;
    u.x = static_cast<double>(rng.next() >> 11) / 9007199254740992.0 * 2.0 - 1.0;
    u.y = static_cast<double>(rng.next() >> 11) / 9007199254740992.0 * 2.0 - 1.0;
    u.z = static_cast<double>(rng.next() >> 11) / 9007199254740992.0;
    const double n = std::sqrt(u.x * u.x + u.y * u.y + u.z * u.z);
    if (n < 0.1) continue;
    u.x /= n;
    u.y /= n;
    u.z /= n;
    bool lit = true;  // every photodiode must see the LED (n_k . u > 0.01)
    for (int k = 0; k < 3; ++k) {
      const est::Vec3 a = est::hypercube_axis(k);
      if (a.x * u.x + a.y * u.y + a.z * u.z < 0.01) lit = false;
    }
    if (!lit) continue;
    const est::Vec3 v = est::direction_from_ratios(est::ratios_from_direction(u));
    ASSERT_NEAR(v.x, u.x, 1e-9) << i;
    ASSERT_NEAR(v.y, u.y, 1e-9) << i;
    ASSERT_NEAR(v.z, u.z, 1e-9) << i;
    ++tested;
  }
  EXPECT_GT(tested, 5000);
  // Straight below the LED: both ratios 0, direction the boresight.
  const est::Vec3 z = est::direction_from_ratios(est::Ratios{});
  EXPECT_NEAR(z.z, 1.0, 1e-15);
  // LED towards +x: Ph_r (azimuth 330 deg) sees more than Ph_l, S_phi > 0.
  est::Vec3 px;
  px.x = 0.3;
  px.z = std::sqrt(1.0 - 0.09);
  EXPECT_GT(est::ratios_from_direction(px).s_phi, 0.0);
  EXPECT_NEAR(est::offset_ratios_from_direction(px).s_phi, 0.3 / px.z, 1e-15);
}

}  // namespace
