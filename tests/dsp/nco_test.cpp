#include "dsp/nco.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace hc::nco;

TEST(NcoTest, FreqWordIsRoundedExactRatio) {
  EXPECT_EQ(freq_word(100000000, 400000), 1073741824u);  // 100 kHz at 400 kHz = quarter turn
  EXPECT_EQ(freq_word(17000000, 400000), 182536110u);    // round(17/400 * 2^32)
  EXPECT_EQ(freq_word(0, 400000), 0u);
}

TEST(NcoTest, SineTableMatchesScaledSineWithin1Point2Lsb) {
  double worst = 0;
  for (uint64_t p = 0; p < (uint64_t{1} << 32); p += 99991) {
    const double ref = 32767.0 * std::sin(2.0 * M_PI * double(p) / 4294967296.0);
    worst = std::max(worst, std::fabs(sin_q15(uint32_t(p)) - ref));
  }
  EXPECT_LT(worst, 1.2);
  EXPECT_EQ(sin_q15(0), 0);
  EXPECT_EQ(sin_q15(0x40000000u), 32767);
  EXPECT_EQ(cos_q15(0), 32767);
  EXPECT_EQ(sin_q15(0xC0000000u), -32767);
}

TEST(NcoTest, SquareOutputsAreSignsOfSinAndCos) {
  EXPECT_EQ(square_i(0x10000000u), 1);
  EXPECT_EQ(square_i(0x90000000u), -1);
  EXPECT_EQ(square_q(0x10000000u), 1);
  EXPECT_EQ(square_q(0x50000000u), -1);
  EXPECT_EQ(square_q(0xD0000000u), 1);
}

TEST(NcoTest, AccumulatorWrapsAndStepsByWord) {
  Nco n(0x40000000u, 0xC0000000u);
  EXPECT_EQ(n.step(), 0xC0000000u);
  EXPECT_EQ(n.step(), 0x00000000u);
  EXPECT_EQ(n.step(), 0x40000000u);
}
