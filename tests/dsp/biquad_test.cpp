#include "dsp/biquad.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>
#include <vector>

#include "dsp/digest.hpp"

using hc::Biquad;
using hc::BiquadCoeffs;

namespace {

std::vector<int32_t> run(Biquad& f, const std::vector<int32_t>& x) {
  std::vector<int32_t> y;
  for (int32_t v : x) y.push_back(f.process(v));
  return y;
}

std::vector<int32_t> impulse(int32_t a, size_t n) {
  std::vector<int32_t> x(n, 0);
  x[0] = a;
  return x;
}

BiquadCoeffs make(int32_t b0, int32_t b1, int32_t b2, int32_t b3, int32_t a1, int32_t a2,
                  unsigned s) {
  BiquadCoeffs c;
  c.b0 = b0;
  c.b1 = b1;
  c.b2 = b2;
  c.b3 = b3;
  c.a1 = a1;
  c.a2 = a2;
  c.shift = s;
  return c;
}

}  // namespace

// y = round((4x + 2x[n-1] + 2y[n-1] + e) / 4): zero at -0.5, pole at 0.5, worked by hand, e the
// fraction dropped at the previous sample (error feedback). n=4: 50/4 = 12.5 -> 13, e = -2;
// n=5: (26 - 2)/4 = 6; n=7: 6/4 = 1.5 -> 2, e = -2; n=8: (4 - 2)/4 = 0.5 -> 1, e = -2;
// n=9: (2 - 2)/4 = 0. Without the feedback, 0.5 -> 1 would repeat forever (a limit cycle).
TEST(BiquadTest, ImpulseResponseOfOnePoleOneZeroIsExact) {
  Biquad f(make(4, 2, 0, 0, -2, 0, 2));
  const std::vector<int32_t> want = {100, 100, 50, 25, 13, 6, 3, 2, 1, 0, 0, 0};
  EXPECT_EQ(run(f, impulse(100, want.size())), want);
}

// The same filter, negative impulse: -12.5 -> -12 (e = -2), (-24 - 2)/4 = -6.5 -> -6 (e = -2),
// (-12 - 2)/4 = -3.5 -> -3 (e = -2), (-6 - 2)/4 = -2, -4/4 = -1, -2/4 = -0.5 -> 0 (e = -2), then
// (0 - 2)/4 = -0.5 -> 0 with e = -2 for ever.
TEST(BiquadTest, NegativeImpulseRoundsHalfUpTowardPlusInfinity) {
  Biquad f(make(4, 2, 0, 0, -2, 0, 2));
  const std::vector<int32_t> want = {-100, -100, -50, -25, -12, -6, -3, -2, -1, 0, 0, 0};
  EXPECT_EQ(run(f, impulse(-100, want.size())), want);
}

// FIR taps b0..b3 = 1, 2, 3, 4 (Q1): the impulse response is the taps, b3 included.
TEST(BiquadTest, FourNumeratorTapsAreAllUsed) {
  Biquad f(make(2, 4, 6, 8, 0, 0, 1));
  const std::vector<int32_t> want = {5, 10, 15, 20, 0, 0};
  EXPECT_EQ(run(f, impulse(5, want.size())), want);
}

// y = round((2x - y[n-2] + e) / 2): poles at +-j/sqrt(2); exercises a2 and its sign. n=8:
// 1/2 -> 1, e = -1; n=9: (0 - 1)/2 -> 0, e = -1; n=10: (-1 - 1)/2 = -1; n=11: 0.
TEST(BiquadTest, SecondPoleCoefficientFeedsBackTwoSamplesLate) {
  Biquad f(make(2, 0, 0, 0, 0, 1, 1));
  const std::vector<int32_t> want = {8, 0, -4, 0, 2, 0, -1, 0, 1, 0, -1, 0};
  EXPECT_EQ(run(f, impulse(8, want.size())), want);
}

// Output clamps at the rails and the clamped value is what feeds back (an op-amp at its rail).
TEST(BiquadTest, OutputSaturatesAndStoresTheClampedValue) {
  BiquadCoeffs c = make(2, 0, 0, 0, -1, 0, 1);
  c.lo = -10;
  c.hi = 10;
  Biquad f(c);  // y = round((2x + y[n-1] + e) / 2)
  const std::vector<int32_t> x = {100, 100, 0, 0, 0, 0, 0, -100, 0};
  // n=3: 5/2 -> 3, e = -1; n=4: (3 - 1)/2 = 1; n=5: 1/2 -> 1, e = -1; n=6: (1 - 1)/2 = 0.
  const std::vector<int32_t> want = {10, 10, 5, 3, 1, 1, 0, -10, -5};
  EXPECT_EQ(run(f, x), want);
}

// With sum|coeff| = 2^31 the accumulator reaches 2^62 at full-scale inputs without overflow.
TEST(BiquadTest, FullScaleInputsAtTheCoefficientBoundDoNotOverflow) {
  Biquad f(make(int32_t{1} << 30, 0, 0, 0, -(int32_t{1} << 30), 0, 29));  // y = 2x + 2y[n-1]
  EXPECT_EQ(f.process(hc::fx::kInt32Min), hc::fx::kInt32Min);
  EXPECT_EQ(f.process(hc::fx::kInt32Min), hc::fx::kInt32Min);
  EXPECT_EQ(f.process(hc::fx::kInt32Max), -2);  // 2 (2^31 - 1) + 2 (-2^31) = -2, exact
}

TEST(BiquadTest, CoefficientsBeyondTheAccumulatorBoundThrow) {
  EXPECT_THROW(Biquad(make(int32_t{1} << 30, 1 << 30, 1, 0, 0, 0, 29)), std::invalid_argument);
  EXPECT_THROW(Biquad(make(1, 0, 0, 0, 0, 0, 30)), std::invalid_argument);
  EXPECT_THROW(Biquad(make(1, 0, 0, 0, 0, 0, 0)), std::invalid_argument);
}

TEST(BiquadTest, ResetClearsStateAndDigestCoversIt) {
  Biquad f(make(4, 2, 1, 1, -2, 1, 2));
  hc::Digest d0;
  f.digest(d0);
  f.process(1000);
  hc::Digest d1;
  f.digest(d1);
  EXPECT_NE(d0.value(), d1.value());
  f.reset();
  hc::Digest d2;
  f.digest(d2);
  EXPECT_EQ(d0.value(), d2.value());
}
