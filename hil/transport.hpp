// Transport: the byte link between the host and a board (a real Mega over USB serial, or the
// virtual board's pseudo-terminal). The HIL harness speaks the link protocol over any of these;
// it never needs to know which one it has.
//
// Contract
// --------
// * write() sends every byte or throws: TransportClosed if the other end went away,
//   TransportError for anything else (including a write that cannot complete in 5 s).
// * read() waits up to `timeout` for at least one byte, then returns what is available (up to
//   `max`); 0 means the timeout passed with nothing received. It throws TransportClosed when the
//   other end went away, so a disconnect is never mistaken for silence.
// * flush() discards bytes received but not yet read and bytes written but not yet sent (what a
//   host does after a board reset, to drop the bootloader's noise).
// * drain() waits until written bytes have left the host.
// * close() is idempotent; after it, is_open() is false and I/O throws TransportClosed.
#ifndef HC_HIL_TRANSPORT_HPP
#define HC_HIL_TRANSPORT_HPP

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace hc::hil {

class TransportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The link is gone (port closed, board unplugged, virtual board stopped, injected disconnect).
class TransportClosed : public TransportError {
 public:
  using TransportError::TransportError;
};

class Transport {
 public:
  virtual ~Transport() = default;

  virtual void write(const uint8_t* data, size_t n) = 0;
  virtual size_t read(uint8_t* buf, size_t max, std::chrono::milliseconds timeout) = 0;
  virtual void flush() = 0;
  virtual void drain() = 0;
  virtual void close() = 0;
  virtual bool is_open() const = 0;
  // Human-readable: what this is and where ("pty /dev/pts/7", "serial /dev/ttyACM0 115200 8N1").
  virtual std::string description() const = 0;

  void write(const std::vector<uint8_t>& bytes) { write(bytes.data(), bytes.size()); }
  // Reads until `n` bytes arrived or `timeout` passed in total; returns how many arrived.
  size_t read_exactly(uint8_t* buf, size_t n, std::chrono::milliseconds timeout);
  // Reads until `n` bytes or the timeout; returns what arrived (possibly fewer than n).
  std::vector<uint8_t> read_bytes(size_t n, std::chrono::milliseconds timeout);
};

inline size_t Transport::read_exactly(uint8_t* buf, size_t n, std::chrono::milliseconds timeout) {
  using clock = std::chrono::steady_clock;
  const auto deadline = clock::now() + timeout;
  size_t got = 0;
  while (got < n) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock::now());
    if (left.count() <= 0) break;
    got += read(buf + got, n - got, left);
  }
  return got;
}

inline std::vector<uint8_t> Transport::read_bytes(size_t n, std::chrono::milliseconds timeout) {
  std::vector<uint8_t> out(n);
  out.resize(read_exactly(out.data(), n, timeout));
  return out;
}

}  // namespace hc::hil

#endif  // HC_HIL_TRANSPORT_HPP
