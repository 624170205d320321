// FaultTransport: wraps a Transport and injects link faults with a seeded PRNG, recording every
// fault it made, so a test can prove that each one was detected (a CRC error, a sequence gap, a
// timeout) and that none passed as a DSP mismatch.
//
// Per byte, in each direction's stream order, one draw of xoshiro256** (dsp/prng.hpp; stream 0
// for written bytes, stream 1 for read bytes, stream 2 for stalls) picks at most one fault:
//   drop       the byte is not delivered
//   flip       one bit (uniform 0..7) of the byte is inverted
//   insert     a random byte is delivered before the byte, then the byte
//   duplicate  the byte is delivered twice
// with the probabilities given (their sum must be <= 1). The decisions depend only on the seed
// and on the byte's index in its direction, never on how the bytes were chunked into calls, so a
// run is reproducible. Besides: a fixed delay before every write, random stalls (probability
// per write/read call, fixed length), and a disconnect once `disconnect_after` bytes (both
// directions, original bytes) have passed: the inner transport is closed and every later call
// throws TransportClosed.
//
// Accounting is exact: events() lists every fault with the index of the original byte it hit,
// and replay() rebuilds from the original bytes what the other end received.
//
// CRC escapes: the board's FRAME for each frame_index in `escape_frames` is, the first time it
// is read, decoded with the protocol's own decoder, one bit of carrier 0's X changed, and
// encoded again with the protocol's own encoder (a valid CRC-16 and COBS, same length): what
// one damaged frame in 65,536 looks like after the CRC check. It happens before the byte faults
// (which see the rewritten bytes) and is listed by escaped_frames(), not events() (replay()
// covers the byte faults only).
#ifndef HC_HIL_FAULT_TRANSPORT_HPP
#define HC_HIL_FAULT_TRANSPORT_HPP

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "dsp/prng.hpp"
#include "hil/transport.hpp"

namespace hc::hil {

struct FaultConfig {
  uint64_t seed = 1;
  enum class Direction { Write, Read, Both } direction = Direction::Both;  // where byte faults go
  double p_drop = 0.0, p_flip = 0.0, p_insert = 0.0, p_duplicate = 0.0;    // per byte
  std::chrono::microseconds write_delay{0};                                // before every write
  double p_stall = 0.0;                                                    // per write/read call
  std::chrono::milliseconds stall{0};
  uint64_t disconnect_after = 0;     // original bytes, both directions (0 = never)
  std::set<uint32_t> escape_frames;  // FRAMEs (by frame_index) damaged past the CRC, once each
};

enum class FaultKind { Drop, Flip, Insert, Duplicate, Stall, Disconnect };
const char* fault_kind_name(FaultKind k);

struct FaultEvent {
  FaultKind kind;
  bool written;     // true: host -> board (write), false: board -> host (read)
  uint64_t offset;  // index of the original byte in its direction (Stall: bytes so far)
  uint8_t original = 0;
  uint8_t result = 0;  // Flip: the byte delivered; Insert: the inserted byte
  uint8_t bit = 0;     // Flip: which bit
};

struct FaultCounts {
  uint64_t drop = 0, flip = 0, insert = 0, duplicate = 0, stall = 0;
  uint64_t written_in = 0, written_out = 0;  // original bytes given to write(), bytes sent on
  uint64_t read_in = 0, read_out = 0;        // bytes read from the inner transport, returned
  bool disconnected = false;
  uint64_t byte_faults() const { return drop + flip + insert + duplicate; }
};

class FaultTransport final : public Transport {
 public:
  // Throws std::invalid_argument for probabilities outside [0, 1] or summing past 1.
  FaultTransport(std::unique_ptr<Transport> inner, const FaultConfig& config);

  void write(const uint8_t* data, size_t n) override;
  size_t read(uint8_t* buf, size_t max, std::chrono::milliseconds timeout) override;
  void flush() override;
  void drain() override;
  void close() override;
  bool is_open() const override;
  std::string description() const override;

  std::vector<FaultEvent> events() const;
  FaultCounts counts() const;
  std::vector<uint32_t> escaped_frames() const;  // frame_index of each FRAME rewritten so far
  // Byte faults on (the default) or off from here on (e.g. a clean set after a faulty one in one
  // session); off draws nothing, so a run stays reproducible from the seed and the switch points.
  void set_byte_faults(bool on) { byte_faults_ = on; }
  Transport& inner() { return *inner_; }

  // What the other end receives when `original` goes through the faults `events` (of the one
  // direction `written`), given that `original` is that direction's whole stream from byte 0.
  static std::vector<uint8_t> replay(const std::vector<uint8_t>& original,
                                     const std::vector<FaultEvent>& events, bool written);

  using Transport::write;

 private:
  // Applies the byte faults to `n` bytes of direction `written`; appends to `out`. Returns how
  // many original bytes were consumed (fewer than n when the disconnect limit is hit).
  size_t mangle(const uint8_t* data, size_t n, bool written, std::vector<uint8_t>& out);
  void maybe_stall();
  // The read stream through the CRC-escape rewriter: whole wire frames (up to each 0x00) out.
  void rewrite(const uint8_t* data, size_t n, std::vector<uint8_t>& out);
  void check_open() const;

  std::unique_ptr<Transport> inner_;
  FaultConfig cfg_;
  uint64_t t_drop_, t_flip_, t_insert_, t_dup_, t_stall_;  // cumulative thresholds in 2^64
  prng::Xoshiro256ss rng_write_, rng_read_, rng_stall_;
  uint64_t offset_[2] = {0, 0};  // [written ? 0 : 1]
  std::atomic<bool> byte_faults_{true};
  std::deque<uint8_t> read_pending_;
  std::vector<uint8_t> frame_;  // rewriter: bytes since the last 0x00
  std::vector<uint32_t> escaped_;
  mutable std::mutex mu_;
  std::vector<FaultEvent> events_;
  FaultCounts counts_;
};

}  // namespace hc::hil

#endif  // HC_HIL_FAULT_TRANSPORT_HPP
