// Consistent Overhead Byte Stuffing (COBS; Cheshire & Baker, IEEE/ACM Trans. Networking 7(2),
// 1999), the serial link's framing (firmware/core/protocol.hpp, docs/protocol.md). Shared by the
// AVR firmware (avr-g++ 5.4, gnu++11, no C++ library, no heap) and the host.
//
// Contract
// --------
// * Encoding removes every 0x00 from the data so that 0x00 can delimit frames: the data is cut at
//   each zero into blocks; each block is sent as a code byte c = 1 + (number of non-zero bytes
//   that follow, 0..254) and those bytes; c < 0xFF means "a 0x00 follows in the data" (except
//   after the last block), c = 0xFF means "254 non-zero bytes, no zero" (a run longer than 254 is
//   split). An empty input encodes as the single byte 0x01. No delimiter is written here.
// * Encoded length: n + 1 for 1 <= n <= 254 (one code byte), n + ceil(n / 254) in general
//   (at most cobs_max_encoded(n) = n + n / 254 + 1). Data ending in a 254-byte non-zero run
//   ends with its 0xFF block (no trailing 0x01 block); the decoder also accepts the 0x01 form.
// * Decoding is the inverse; the only malformed input is one that ends inside a block (a code
//   byte promised more bytes than arrived) or contains a 0x00 (cobs_decode: error).
// * CobsDecoder<N> decodes a byte stream one byte at a time into its own N-byte buffer: 0x00
//   ends a frame; an empty frame (0x00 right after 0x00) is idle fill and ignored; a frame that
//   ends inside a block is reported truncated; data beyond N bytes reports oversized once and
//   the rest up to the next 0x00 is discarded. After any error the decoder is in sync again at
//   the next 0x00: one bad byte costs at most the frame it is in.
// No dynamic memory, no exceptions, nothing that depends on the width of int.
#ifndef HC_FIRMWARE_CORE_COBS_HPP
#define HC_FIRMWARE_CORE_COBS_HPP

#include <stdint.h>

namespace hc {
namespace proto {

// Largest encoded length of n data bytes (no delimiter).
inline uint16_t cobs_max_encoded(uint16_t n) {
  return static_cast<uint16_t>(n + n / 254u + 1u);
}

// Streaming encoder into a caller's buffer: begin at out[0]; put() each data byte; finish()
// closes the last block and returns the encoded length, or 0 if cap was too small (the buffer's
// contents are then unspecified).
class CobsEncoder {
 public:
  CobsEncoder(uint8_t* out, uint16_t cap)
      : out_(out), cap_(cap), pos_(0), code_pos_(0), code_(1), full_(false), ok_(true) {
    reserve_code();
  }
  void put(uint8_t b) {
    if (full_) {  // a 254-byte block closes only once more data follows (no trailing 0x01)
      full_ = false;
      close_block();
    }
    if (b == 0) {
      close_block();
      return;
    }
    write(b);
    code_ = static_cast<uint8_t>(code_ + 1u);
    if (code_ == 0xFFu) full_ = true;
  }
  uint16_t finish() {
    if (ok_) out_[code_pos_] = code_;
    return ok_ ? pos_ : 0;
  }
  bool ok() const { return ok_; }

 private:
  void write(uint8_t b) {
    if (pos_ >= cap_) {
      ok_ = false;
      return;
    }
    out_[pos_] = b;
    pos_ = static_cast<uint16_t>(pos_ + 1u);
  }
  void reserve_code() {
    code_pos_ = pos_;
    code_ = 1;
    write(0);  // placeholder, patched by close_block()/finish()
  }
  void close_block() {
    if (ok_) out_[code_pos_] = code_;
    reserve_code();
  }

  uint8_t* out_;
  uint16_t cap_;
  uint16_t pos_;
  uint16_t code_pos_;
  uint8_t code_;
  bool full_;
  bool ok_;
};

// Whole-buffer encode: returns the encoded length (no delimiter), 0 if cap is too small.
inline uint16_t cobs_encode(const uint8_t* in, uint16_t n, uint8_t* out, uint16_t cap) {
  CobsEncoder e(out, cap);
  for (uint16_t i = 0; i < n; ++i) e.put(in[i]);
  return e.finish();
}

// Whole-buffer decode of one encoded frame (no delimiter). True and *out_len set on success;
// false if the input contains 0x00, ends inside a block, or the output exceeds cap.
inline bool cobs_decode(const uint8_t* in, uint16_t n, uint8_t* out, uint16_t cap,
                        uint16_t* out_len) {
  uint16_t i = 0;
  uint16_t len = 0;
  while (i < n) {
    const uint8_t code = in[i];
    if (code == 0) return false;
    i = static_cast<uint16_t>(i + 1u);
    for (uint8_t k = 1; k < code; ++k) {
      if (i >= n || in[i] == 0 || len >= cap) return false;
      out[len] = in[i];
      len = static_cast<uint16_t>(len + 1u);
      i = static_cast<uint16_t>(i + 1u);
    }
    if (code != 0xFFu && i < n) {  // the block's zero, unless this was the last block
      if (len >= cap) return false;
      out[len] = 0;
      len = static_cast<uint16_t>(len + 1u);
    }
  }
  *out_len = len;
  return true;
}

// Byte-at-a-time decoder of a 0x00-delimited COBS stream into an N-byte buffer (N <= 65535).
template <uint16_t N>
class CobsDecoder {
 public:
  enum Result {
    kNone = 0,       // nothing to report (byte consumed; also an empty frame, i.e. idle fill)
    kFrame = 1,      // a complete frame: data()[0 .. length()) until the next push()
    kTruncated = 2,  // the 0x00 came inside a block: bytes were lost; frame dropped
    kOversized = 3   // more than N decoded bytes: reported once, rest discarded up to 0x00
  };

  CobsDecoder() { restart(); }

  Result push(uint8_t b) {
    if (b == 0) {
      Result r = kNone;
      if (discard_ || !in_frame_) {
        r = kNone;
      } else if (remaining_ != 0) {
        r = kTruncated;
      } else {
        r = kFrame;
        frame_len_ = len_;
      }
      restart();
      return r;
    }
    if (discard_) return kNone;
    in_frame_ = true;
    if (remaining_ == 0) {  // b is a code byte
      if (code_ != 0xFFu && !append(0)) return kOversized;
      code_ = b;
      remaining_ = static_cast<uint8_t>(b - 1u);
      return kNone;
    }
    remaining_ = static_cast<uint8_t>(remaining_ - 1u);
    return append(b) ? kNone : kOversized;
  }

  const uint8_t* data() const { return buf_; }
  uint16_t length() const { return frame_len_; }
  // True while bytes of an unfinished frame are held (for diagnostics).
  bool in_frame() const { return in_frame_; }

 private:
  bool append(uint8_t b) {
    if (len_ >= N) {
      discard_ = true;
      return false;
    }
    buf_[len_] = b;
    len_ = static_cast<uint16_t>(len_ + 1u);
    return true;
  }
  void restart() {
    len_ = 0;
    remaining_ = 0;
    code_ = 0xFFu;  // no implicit zero before the first block
    in_frame_ = false;
    discard_ = false;
  }

  uint8_t buf_[N];
  uint16_t len_;
  uint16_t frame_len_ = 0;
  uint8_t remaining_;
  uint8_t code_;
  bool in_frame_;
  bool discard_;
};

}  // namespace proto
}  // namespace hc

#endif  // HC_FIRMWARE_CORE_COBS_HPP
