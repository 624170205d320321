#include "dsp/fixed.hpp"

#include <gtest/gtest.h>

#include <cstdint>

#include "dsp/digest.hpp"

using namespace hc::fx;

TEST(FixedTest, ShrFloorRoundsTowardMinusInfinity) {
  EXPECT_EQ(shr_floor(7, 1), 3);
  EXPECT_EQ(shr_floor(-7, 1), -4);
  EXPECT_EQ(shr_floor(-8, 3), -1);
  EXPECT_EQ(shr_floor(-9, 3), -2);
  EXPECT_EQ(shr_floor(-1, 62), -1);
  EXPECT_EQ(shr_floor(INT64_MIN, 62), -2);
  EXPECT_EQ(shr_floor(INT64_MAX, 62), 1);
  EXPECT_EQ(shr_floor(5, 0), 5);
}

TEST(FixedTest, ShrRoundRoundsHalfUp) {
  EXPECT_EQ(shr_round(5, 1), 3);    // 2.5 -> 3
  EXPECT_EQ(shr_round(-5, 1), -2);  // -2.5 -> -2
  EXPECT_EQ(shr_round(-6, 2), -1);  // -1.5 -> -1
  EXPECT_EQ(shr_round(6, 2), 2);    // 1.5 -> 2
  EXPECT_EQ(shr_round(-7, 2), -2);  // -1.75 -> -2
}

TEST(FixedTest, ShiftsAgreeWithExactDivisionOverARange) {
  for (int64_t x = -4096; x <= 4096; ++x) {
    for (unsigned n = 1; n < 8; ++n) {
      const int64_t d = int64_t{1} << n;
      int64_t fl = x / d;
      if ((x % d != 0) && (x < 0)) --fl;
      ASSERT_EQ(shr_floor(x, n), fl) << x << " >> " << n;
      int64_t y = 2 * x + d;  // round(x/d) half up = floor((2x + d) / 2d)
      int64_t r = y / (2 * d);
      if ((y % (2 * d) != 0) && (y < 0)) --r;
      ASSERT_EQ(shr_round(x, n), r) << x << " >> " << n;
    }
  }
}

TEST(FixedTest, SaturationClampsInsteadOfWrapping) {
  EXPECT_EQ(sat32(int64_t{1} << 40), kInt32Max);
  EXPECT_EQ(sat32(-(int64_t{1} << 40)), kInt32Min);
  EXPECT_EQ(sat32(12345), 12345);
  EXPECT_EQ(sat16(40000), kInt16Max);
  EXPECT_EQ(sat16(-40000), kInt16Min);
  EXPECT_EQ(add_sat32(kInt32Max, 1), kInt32Max);
  EXPECT_EQ(sub_sat32(kInt32Min, 1), kInt32Min);
}

TEST(FixedTest, Q31AndQ15MultipliesRoundAndSaturate) {
  EXPECT_EQ(mul_q31(kInt32Min, kInt32Min), kInt32Max);  // -1 * -1 saturates
  EXPECT_EQ(mul_q31(1 << 30, 1 << 30), 1 << 29);        // 0.5 * 0.5 = 0.25
  EXPECT_EQ(mul_q31(1 << 30, -(1 << 30)), -(1 << 29));
  EXPECT_EQ(mul_q15(kInt16Min, kInt16Min), kInt16Max);
  EXPECT_EQ(mul_q15(16384, 16384), 8192);
  EXPECT_EQ(mul_q15(3, 16384), 2);  // 1.5 LSB rounds half up to 2
  EXPECT_EQ(mul_shr_round_sat(1000000, 3000000, 10), 2929687500 > kInt32Max ? kInt32Max : 0);
}

TEST(FixedTest, IsqrtIsFloorOfSquareRoot) {
  EXPECT_EQ(isqrt64(0), 0u);
  EXPECT_EQ(isqrt64(1), 1u);
  EXPECT_EQ(isqrt64(15), 3u);
  EXPECT_EQ(isqrt64(16), 4u);
  EXPECT_EQ(isqrt64(UINT64_MAX), 4294967295u);
  for (uint64_t r = 1; r < 70000; r += 7) {
    ASSERT_EQ(isqrt64(r * r), r);
    ASSERT_EQ(isqrt64(r * r - 1), r - 1);
  }
}

TEST(DigestTest, MatchesFnv1aReferenceValues) {
  hc::Digest empty;
  EXPECT_EQ(empty.value(), 0xCBF29CE484222325ull);
  hc::Digest a;
  a.byte('a');
  EXPECT_EQ(a.value(), 0xAF63DC4C8601EC8Cull);  // FNV-1a 64 of "a"
  hc::Digest w;
  w.u32(0x64636261u);  // "abcd" little-endian
  hc::Digest s;
  for (char c : {'a', 'b', 'c', 'd'}) s.byte(static_cast<uint8_t>(c));
  EXPECT_EQ(w.value(), s.value());
}
