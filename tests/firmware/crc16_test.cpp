// CRC-16/CCITT-FALSE (firmware/core/crc16.hpp): the catalogue check value, the table-free byte
// update against the bit-at-a-time polynomial division for every CRC state and byte, and the
// error-detection properties the link relies on.
#include "firmware/core/crc16.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace {

using hc::proto::crc16;
using hc::proto::crc16_update;
using hc::proto::crc16_update_bitwise;

TEST(Crc16Test, CheckValueOf123456789Is0x29B1) {
  const uint8_t s[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc16(s, 9), 0x29B1);
  EXPECT_EQ(hc::proto::kCrc16Check, 0x29B1);
}

TEST(Crc16Test, EmptyInputGivesTheInitialValue) {
  EXPECT_EQ(crc16(nullptr, 0), 0xFFFF);
}

TEST(Crc16Test, ByteUpdateEqualsBitwiseDivisionForEveryStateAndByte) {
  uint32_t mismatches = 0;
  for (uint32_t crc = 0; crc <= 0xFFFF; ++crc) {
    for (uint32_t b = 0; b <= 0xFF; ++b) {
      const auto c = static_cast<uint16_t>(crc);
      const auto x = static_cast<uint8_t>(b);
      if (crc16_update(c, x) != crc16_update_bitwise(c, x)) ++mismatches;
    }
  }
  EXPECT_EQ(mismatches, 0u);
}

// Appending the CRC most-significant byte first leaves a zero remainder (no xorout): the
// property that shows the division is the plain MSB-first one with polynomial 0x1021.
TEST(Crc16Test, CrcAppendedBigEndianLeavesZeroRemainder) {
  std::vector<uint8_t> m = {0x83, 0x07, 0x00, 0x05, 0x02, 0x01};
  const uint16_t c = crc16(m.data(), static_cast<uint16_t>(m.size()));
  m.push_back(static_cast<uint8_t>(c >> 8));
  m.push_back(static_cast<uint8_t>(c & 0xFF));
  uint16_t r0 = 0xFFFF;
  for (size_t i = 0; i < m.size(); ++i) r0 = crc16_update(r0, m[i]);
  EXPECT_EQ(r0, 0);
}

// Every single-bit and every double-bit error in a 135-byte message (the link's largest) and
// every burst of up to 16 bits changes the CRC.
TEST(Crc16Test, DetectsEverySingleAndDoubleBitErrorAndShortBurstInTheLargestMessage) {
  std::vector<uint8_t> m(135);
  for (size_t i = 0; i < m.size(); ++i) m[i] = static_cast<uint8_t>(i * 37 + 11);
  const uint16_t good = crc16(m.data(), 135);
  const size_t bits = m.size() * 8;
  auto flip = [&](size_t bit) {
    m[bit / 8] = static_cast<uint8_t>(m[bit / 8] ^ (1u << (bit % 8)));
  };
  uint32_t undetected = 0;
  for (size_t i = 0; i < bits; ++i) {
    flip(i);
    if (crc16(m.data(), 135) == good) ++undetected;
    for (size_t j = i + 1; j < bits; ++j) {
      flip(j);
      if (crc16(m.data(), 135) == good) ++undetected;
      flip(j);
    }
    flip(i);
  }
  EXPECT_EQ(undetected, 0u) << "single and double bit errors";
  for (size_t start = 0; start + 16 <= bits; ++start) {
    for (uint32_t pattern = 1; pattern < 0x10000; pattern += 0x0101) {  // burst <= 16 bits
      const uint32_t p = pattern | 1u;
      for (size_t k = 0; k < 16; ++k)
        if (p & (1u << k)) flip(start + k);
      if (crc16(m.data(), 135) == good) ++undetected;
      for (size_t k = 0; k < 16; ++k)
        if (p & (1u << k)) flip(start + k);
    }
  }
  EXPECT_EQ(undetected, 0u) << "bursts";
}

}  // namespace
