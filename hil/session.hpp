// Session: the host side of the link protocol (docs/protocol.md) over any Transport: the
// handshake that survives the reset a port open causes (§7), request/reply with retries, the
// stream of FRAMEs, and exact accounting of every message the link lost or damaged.
//
// * Every message sent gets the next seq (0, 1, 2, ... mod 2^16). Every byte received goes
//   through one proto::Decoder (host side), whose counters say what was dropped and why; the
//   board's seq numbers go through a SeqGapCounter from the HELLO_RESP on, so a lost board
//   message is counted even when nothing else shows it.
// * Requests (GET_CONFIG, SET_CONFIG parts and COMMIT_CONFIG, SET_MODE, GET_STATUS parts,
//   SAVE_CONFIG) wait for their reply (CONFIG, or the CONFIG_RESULT/STATUS/ACK/NAK whose ref_seq
//   is the request's) and are re-sent up to `retries` times when the reply does not come within
//   `reply_timeout`: on a faulty link the request or its reply may be lost, and each of these
//   requests may be repeated without harm. A late reply to an earlier attempt counts.
// * Configuration goes in short messages (docs/protocol.md §11): set_config() sends the image in
//   kConfigParts parts, each ACKed, then COMMIT_CONFIG with the image's CRC, answered by the
//   check result and the CRC of the configuration the board then runs (compared with ours).
//   get_status() reads the STATUS record in two halves.
//   A NAK is not retried: it is the board's answer (SessionError kind Refused, naming it).
//   FRAMEs and other messages that arrive while waiting are queued for receive(), never lost.
// * A vanished link (TransportClosed) becomes SessionError kind Closed, naming the port.
#ifndef HC_HIL_SESSION_HPP
#define HC_HIL_SESSION_HPP

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "firmware/core/protocol.hpp"
#include "hil/transport.hpp"

namespace hc::hil {

enum class SessionErrorKind {
  NoAnswer,         // handshake: no HELLO_RESP within the timeout
  VersionMismatch,  // handshake: the firmware speaks another protocol version
  Refused,          // the board answered NAK (or CONFIG with a check failure)
  Timeout,          // a reply did not come after every retry
  Closed,           // the link went away
};

class SessionError : public std::runtime_error {
 public:
  SessionError(SessionErrorKind kind, const std::string& what)
      : std::runtime_error(what), kind_(kind) {}
  SessionErrorKind kind() const { return kind_; }

 private:
  SessionErrorKind kind_;
};

// docs/protocol.md §7, in milliseconds. boot_wait is 0 where the transport already waited for
// the bootloader (SerialTransport's DTR pulse) or nothing resets the board on open.
struct HandshakeTiming {
  std::chrono::milliseconds boot_wait{proto::kBootWaitMs};
  std::chrono::milliseconds hello_retry{proto::kHelloRetryMs};
  std::chrono::milliseconds hello_burst{proto::kHelloBurstMs};
  std::chrono::milliseconds bootloader_quiet{proto::kBootloaderQuietMs};
  std::chrono::milliseconds timeout{proto::kHandshakeTimeoutMs};
};

struct BoardInfo {
  proto::HelloResp hello{};
  std::string firmware_version;  // "1.0.0"
  std::string build_id;          // build identifier, NUL padding removed
  std::string eeprom_status;     // "loaded from EEPROM", "defaults: EEPROM blank (never saved)"...
  double handshake_s = 0;        // from the start of handshake() to the reply
  uint32_t hellos_sent = 0;
};

// "defaults because the EEPROM image has a bad CRC (reset mid-write?)" etc. for kEeprom*.
std::string eeprom_status_text(uint8_t status);
std::string mode_name(uint8_t mode);  // "idle", "live", "realtime", "lockstep"
// "bad length", "unknown type", "bad value at payload offset 3", "wrong mode (board in live)"...
std::string nak_text(const proto::NakMsg& nak);

struct Message {
  uint8_t type = 0;
  uint16_t seq = 0;
  std::vector<uint8_t> payload;
  double host_time_s = 0;  // when its last byte was read, seconds since the session started
};

struct LinkCounters {
  proto::RxCounters rx{};          // host decoder: ok, crc, truncated, malformed, oversized, ...
  uint32_t board_seq_missing = 0;  // board messages lost (gaps in their seq)
  uint32_t board_seq_gaps = 0;
  uint32_t board_seq_repeats = 0;
  uint32_t retries = 0;  // requests re-sent after a reply timeout
  uint32_t naks = 0;     // NAKs received (any request)
  uint64_t bytes_sent = 0, bytes_received = 0;
  // Frames dropped by the decoder, all reasons (crc + truncated + malformed + oversized +
  // unknown_type + bad_length).
  uint32_t rx_dropped() const {
    return rx.crc + rx.truncated + rx.malformed + rx.oversized + rx.unknown_type + rx.bad_length;
  }
};

class Session {
 public:
  // `port` names the link in messages ("/dev/ttyACM0", "virtual board /dev/pts/5").
  Session(Transport& transport, std::string port);

  // §7: waits timing.boot_wait, flushes, sends 0x00 0x00 + HELLO every hello_retry for
  // hello_burst, then quiet for bootloader_quiet and again, until timing.timeout. Checks the
  // protocol version. Throws SessionError NoAnswer ("no HELLO response from PORT within 11 s
  // (firmware flashed? 500000 baud? another program on the port?)") or VersionMismatch ("PORT
  // runs protocol version 2, this host speaks 1: flash firmware X or use a matching host").
  BoardInfo handshake(const HandshakeTiming& timing = {});

  // Replies within reply_timeout, up to retries re-sends (defaults: 300 ms, 3).
  void set_reply_policy(std::chrono::milliseconds reply_timeout, int retries);

  proto::ConfigMsg get_config();
  // Throws SessionError Refused if the board's check rejects it (naming the check code) or if
  // the board reports another configuration CRC than the one sent.
  proto::ConfigResultMsg set_config(const proto::DeviceConfig& config);
  void save_config();
  void set_mode(uint8_t mode, bool reset_counters);
  proto::StatusMsg get_status();

  // Fire and forget; return the seq used.
  uint16_t send_samples(const proto::SamplesMsg& block);
  uint16_t send_heading(uint32_t heading_turns);

  // The next message from the board (queued ones first), or nullopt if none arrives within
  // `timeout`. Throws SessionError Closed when the link goes away.
  std::optional<Message> receive(std::chrono::milliseconds timeout);
  // Reads whatever has arrived (without waiting) into the queue; returns the queue's size.
  size_t poll();

  // Lockstep convenience: sends the block, then waits up to `timeout` for the FRAME with its
  // frame_index (other FRAMEs and messages stay queued). nullopt if it did not come.
  std::optional<proto::FrameMsg> exchange(const proto::SamplesMsg& block,
                                          std::chrono::milliseconds timeout);

  const LinkCounters& counters() const { return counters_; }
  const std::string& port() const { return port_; }
  Transport& transport() { return transport_; }
  double now_s() const;  // seconds since the session started

 private:
  void send_raw(const uint8_t* bytes, size_t n);
  template <typename F, typename M>
  uint16_t send(F encode, const M& m);
  uint16_t send_empty(uint8_t type);
  // Reads bytes for up to `timeout`, decoding into the queue; true if a message was queued.
  bool pump(std::chrono::milliseconds timeout);
  // Sends with `resend` until `accept` takes a queued message (which is then removed).
  // `accept` is asked with the seq of every attempt so far (a late reply counts).
  Message request(const std::function<uint16_t()>& resend,
                  const std::function<bool(const Message&, uint16_t seq)>& accept,
                  const char* what);

  Transport& transport_;
  std::string port_;
  proto::Decoder decoder_{proto::kSideHost};
  proto::SeqGapCounter<uint16_t> board_seq_;
  bool seq_started_ = false;
  uint16_t seq_ = 0;
  std::deque<Message> queue_;
  LinkCounters counters_;
  std::chrono::milliseconds reply_timeout_{300};
  int retries_ = 3;
  std::chrono::steady_clock::time_point t0_;
};

// ---------------------------------------------------------------------------------------------
// What a run asks of a faulty link (docs/protocol.md §11). Every exchange of the handshake and of
// a set's configuration is a request and its reply, both of which must arrive intact: with each
// byte damaged independently with probability p, a round trip of w wire bytes survives with
// (1 - p)^w, and a request given `attempts` tries fails with (1 - (1 - p)^w)^attempts.
// ---------------------------------------------------------------------------------------------
struct LinkExchange {
  std::string what;   // "SET_CONFIG part"
  unsigned bytes;     // request + reply on the wire
  unsigned attempts;  // tries before the run fails
  unsigned count;     // how many a run makes
};

// Reply policy with fault injection (hypercube hil --inject-faults), and the bound it is chosen
// for: the handshake and one set's configuration and status fail together with probability
// below kConfigFailureBound at every accepted rate.
constexpr std::chrono::milliseconds kFaultReplyTimeout{300};
constexpr int kFaultRetries = 40;
constexpr double kConfigFailureBound = 1e-6;

// HELLOs handshake() sends before it gives up with this timing.
unsigned hello_attempts(const HandshakeTiming& timing);
// The handshake and the requests of one set as harness.cpp and analog.cpp make them (SET_MODE
// idle with reset, set_config, SET_MODE for the run, SET_MODE idle, get_status).
std::vector<LinkExchange> run_exchanges(const HandshakeTiming& timing, int retries);
// Probability that at least one exchange fails at per-byte fault rate p (union bound: the sum).
double config_failure_probability(double p, const std::vector<LinkExchange>& exchanges);
// The highest p whose failure probability stays below `bound` (bisection to 1e-6).
double max_fault_rate(const std::vector<LinkExchange>& exchanges, double bound);

}  // namespace hc::hil

#endif  // HC_HIL_SESSION_HPP
