#include "dsp/prng.hpp"

#include <gtest/gtest.h>

#include <cmath>

using hc::prng::Xoshiro256ss;

TEST(PrngTest, SplitMix64MatchesReferenceOutputs) {
  uint64_t x = 0;
  EXPECT_EQ(hc::prng::splitmix64(x), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(hc::prng::splitmix64(x), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(hc::prng::splitmix64(x), 0x06C45D188009454Full);
}

TEST(PrngTest, Xoshiro256StarStarMatchesReferenceFromState1234) {
  // Reference: the authors' xoshiro256starstar.c with s = {1, 2, 3, 4}.
  Xoshiro256ss g(0);
  const uint64_t s[4] = {1, 2, 3, 4};
  g.set_state(s);
  EXPECT_EQ(g.next(), 11520u);
  EXPECT_EQ(g.next(), 0u);
  EXPECT_EQ(g.next(), 1509978240u);
  EXPECT_EQ(g.next(), 1215971899390074240u);
}

TEST(PrngTest, SameSeedAndStreamGiveTheSameSequenceOthersDiffer) {
  Xoshiro256ss a(42, 3), b(42, 3), c(42, 4), d(43, 3);
  for (int i = 0; i < 100; ++i) {
    const uint64_t va = a.next();
    EXPECT_EQ(va, b.next());
    EXPECT_NE(va, c.next());
    EXPECT_NE(va, d.next());
  }
}

TEST(PrngTest, GaussRawHasStatedMeanAndSigma) {
  Xoshiro256ss g(2024);
  const int n = 400000;
  double sum = 0, sum2 = 0, sum4 = 0;
  int32_t lo = 0, hi = 0;
  for (int i = 0; i < n; ++i) {
    const int32_t v = g.gauss_raw();
    sum += v;
    sum2 += double(v) * v;
    sum4 += double(v) * v * double(v) * v;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  const double sigma = double(hc::prng::kGaussSigmaQ16) / 65536.0;
  const double mean = sum / n;
  const double var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean / sigma, 0.0, 5.0 / std::sqrt(n));  // 5 standard errors
  EXPECT_NEAR(std::sqrt(var) / sigma, 1.0, 0.005);
  EXPECT_NEAR(sum4 / n / (var * var), 2.7, 0.03);  // Irwin-Hall(4) kurtosis = 3 - 6/(5*4)
  EXPECT_GE(lo, -131070);
  EXPECT_LE(hi, 131070);
}

TEST(PrngTest, GaussScaledHonoursSigmaInCallerUnits) {
  Xoshiro256ss g(7);
  const int n = 200000;
  const int64_t sigma_q16 = 1000 * 65536;  // sigma = 1000 units
  double sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double v = double(g.gauss_scaled(sigma_q16));
    sum2 += v * v;
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 1000.0, 5.0);
  Xoshiro256ss z(7);
  EXPECT_EQ(z.gauss_scaled(0), 0);
}
