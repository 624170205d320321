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

TEST(FixedTest, Mul64x32ShrRoundIsExactAndBothPathsAgree) {
  // Against exact 128-bit arithmetic, on edge values and a pseudo-random sweep.
  __extension__ typedef __int128 i128;
  auto want = [](int64_t x, int32_t c, unsigned n) {
    const i128 p = static_cast<i128>(x) * c + (static_cast<i128>(1) << (n - 1));
    i128 q = p / (static_cast<i128>(1) << n);
    if (p % (static_cast<i128>(1) << n) != 0 && p < 0) --q;  // floor
    return static_cast<int64_t>(q);
  };
  const int64_t xs[] = {0,
                        1,
                        -1,
                        12345678901234,
                        -12345678901234,
                        (int64_t{1} << 62) - 1,
                        -(int64_t{1} << 62) + 1,
                        0x7FFFFFFF,
                        -0x80000000LL,
                        0x100000000LL};
  const int32_t cs[] = {0, 1, -1, kInt32Max, kInt32Min, 1 << 30, 12345, -98765};
  for (int64_t x : xs) {
    for (int32_t c : cs) {
      for (unsigned n = 31; n <= 62; ++n) {  // results fit int64 for n >= 31
        ASSERT_EQ(mul64x32_shr_round(x, c, n), want(x, c, n)) << x << " " << c << " " << n;
        ASSERT_EQ(mul64x32_shr_round_portable(x, c, n), want(x, c, n)) << x << " " << c << " " << n;
      }
    }
  }
  uint64_t s = 88172645463325252ull;
  for (int i = 0; i < 200000; ++i) {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    const int64_t x = static_cast<int64_t>(s) >> 2;  // |x| < 2^62
    const int32_t c = static_cast<int32_t>(s >> 17);
    const unsigned n = 1 + static_cast<unsigned>(s % 62);
    if (n < 31) continue;
    ASSERT_EQ(mul64x32_shr_round(x, c, n), want(x, c, n));
    ASSERT_EQ(mul64x32_shr_round_portable(x, c, n), want(x, c, n));
  }
}
