// CRC-16/CCITT-FALSE (also catalogued as CRC-16/IBM-3740) for the serial link's frames
// (firmware/core/protocol.hpp, docs/protocol.md). Shared by the AVR firmware (avr-g++ 5.4,
// gnu++11, no C++ library) and the host.
//
// Parameters (Rocksoft model): width 16, poly 0x1021, init 0xFFFF, refin false, refout false,
// xorout 0x0000; check value CRC("123456789") = 0x29B1.
//
// Why this CRC: it detects every single-, double- and odd-count bit error and every burst up to
// 16 bits in frames far longer than the link's 138-byte maximum, and its byte-wise update needs
// no table (a 256-entry uint16 table would cost 512 bytes of the AVR's 8 KiB RAM unless put in
// PROGMEM, which the host does not have). crc16_update() is the shift-and-xor form of one byte
// of the MSB-first polynomial division, in 8-bit operations; crc16_update_bitwise() is the
// textbook bit-at-a-time division, kept as the reference the tests compare it against.
#ifndef HC_FIRMWARE_CORE_CRC16_HPP
#define HC_FIRMWARE_CORE_CRC16_HPP

#include <stdint.h>

namespace hc {
namespace proto {

static const uint16_t kCrc16Init = 0xFFFFu;
static const uint16_t kCrc16Poly = 0x1021u;
static const uint16_t kCrc16Check = 0x29B1u;  // CRC of the 9 ASCII bytes "123456789"

// One byte into the running CRC: the byte-wise form of crc = (crc << 8) ^ (x << 12) ^ (x << 5)
// ^ x with x = (crc >> 8) ^ byte, x ^= x >> 4 (16-bit arithmetic), split into its two result
// bytes so that the AVR needs only 8-bit operations (no 16-bit shift loops: ~15 cycles a byte).
// Nothing depends on the width of int.
inline uint16_t crc16_update(uint16_t crc, uint8_t byte) {
  uint8_t x = static_cast<uint8_t>(static_cast<uint8_t>(crc >> 8) ^ byte);
  x = static_cast<uint8_t>(x ^ (x >> 4));
  const uint8_t lo = static_cast<uint8_t>(crc & 0xFFu);
  const uint8_t hi = static_cast<uint8_t>(lo ^ static_cast<uint8_t>(x << 4) ^ (x >> 3));
  const uint8_t nlo = static_cast<uint8_t>(static_cast<uint8_t>(x << 5) ^ x);
  return static_cast<uint16_t>((static_cast<unsigned>(hi) << 8) | nlo);
}

// The same, one bit at a time (reference for the tests).
inline uint16_t crc16_update_bitwise(uint16_t crc, uint8_t byte) {
  crc = static_cast<uint16_t>(crc ^ static_cast<uint16_t>(static_cast<unsigned>(byte) << 8));
  for (uint8_t i = 0; i < 8; ++i) {
    const bool msb = (crc & 0x8000u) != 0;
    crc = static_cast<uint16_t>(static_cast<unsigned>(crc << 1) & 0xFFFFu);
    if (msb) crc = static_cast<uint16_t>(crc ^ kCrc16Poly);
  }
  return crc;
}

// CRC of n bytes, starting from kCrc16Init.
inline uint16_t crc16(const uint8_t* data, uint16_t n) {
  uint16_t crc = kCrc16Init;
  for (uint16_t i = 0; i < n; ++i) crc = crc16_update(crc, data[i]);
  return crc;
}

}  // namespace proto
}  // namespace hc

#endif  // HC_FIRMWARE_CORE_CRC16_HPP
