// State and stream digests: 64-bit FNV-1a over little-endian integer bytes.
//
// Used to checkpoint stateful blocks (a divergence is then located at the first differing
// checkpoint) and to compare whole output streams across compilers and optimisation levels.
// Integers are fed byte by byte in little-endian order, so the digest does not depend on the
// host's endianness. Not a cryptographic hash (vector files use SHA-256 for that).
#ifndef HC_DSP_DIGEST_HPP
#define HC_DSP_DIGEST_HPP

#include <stdint.h>

namespace hc {

class Digest {
 public:
  static const uint64_t kOffset = 0xCBF29CE484222325ull;
  static const uint64_t kPrime = 0x100000001B3ull;

  Digest() : h_(kOffset) {}

  void byte(uint8_t b) {
    h_ ^= b;
    h_ *= kPrime;
  }
  void u64(uint64_t v) {
    for (int i = 0; i < 8; ++i) byte(static_cast<uint8_t>(v >> (8 * i)));
  }
  void u32(uint32_t v) {
    for (int i = 0; i < 4; ++i) byte(static_cast<uint8_t>(v >> (8 * i)));
  }
  void i64(int64_t v) { u64(static_cast<uint64_t>(v)); }
  void i32(int32_t v) { u32(static_cast<uint32_t>(v)); }

  uint64_t value() const { return h_; }

 private:
  uint64_t h_;
};

}  // namespace hc

#endif  // HC_DSP_DIGEST_HPP
