// libFuzzer target for the link decoder (firmware/core/protocol.hpp): arbitrary bytes go through
// a board-side and a host-side Decoder one byte at a time, as from a serial port. Checked on
// every input (a violation traps):
//  * no crash, overflow or undefined behaviour (ASan, UBSan);
//  * accounting: every non-empty 0x00-terminated frame lands in exactly one counter (ok or one
//    drop counter); an unterminated tail may add one (oversized, counted when detected);
//  * every delivered message parses with its type's parser, and re-encoding the parsed message
//    reproduces the payload byte for byte (the layouts are bijective).
// Smoke run from CTest (fuzz.protocol); a campaign by hand:
//   build/clang/tests/fuzz/protocol_fuzz -max_total_time=600 tests/fuzz/corpus/protocol
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "firmware/core/protocol.hpp"

namespace {

namespace p = hc::proto;

void check(bool ok) {
  if (!ok) __builtin_trap();
}

uint32_t counted(const p::Decoder& d) {
  const p::RxCounters& c = d.counters();
  return c.ok + c.crc + c.truncated + c.malformed + c.oversized + c.unknown_type + c.bad_length;
}

// Re-encodes what a parser produced and compares the payload with the original.
template <typename M, typename E>
void reencode(const M& m, E encode, const p::Decoder& d) {
  uint8_t out[p::kMaxWireFrame];
  const uint16_t n = encode(m, d.seq(), out, sizeof out);
  check(n > 0);
  p::Decoder again(d.type() < 0x80 ? p::kSideBoard : p::kSideHost);
  bool got = false;
  for (uint16_t i = 0; i < n; ++i) got = again.push(out[i]);
  check(got && again.type() == d.type() && again.seq() == d.seq());
  check(again.payload_len() == d.payload_len());
  check(std::memcmp(again.payload(), d.payload(), d.payload_len()) == 0);
}

void on_message(const p::Decoder& d) {
  const uint8_t* pl = d.payload();
  const uint16_t n = d.payload_len();
  switch (d.type()) {
    case p::msg::kHello: {
      p::HelloReq m;
      check(p::parse_hello(pl, n, &m));
      reencode(m, p::encode_hello, d);
      break;
    }
    case p::msg::kSetConfig: {
      p::SetConfigPart m;
      check(p::parse_set_config(pl, n, &m));
      reencode(m, p::encode_set_config, d);
      uint8_t image[p::kDeviceConfigLen] = {};
      std::memcpy(image, m.bytes, p::kConfigPartBytes);
      p::DeviceConfig c;
      p::read_device_config(image, &c);
      uint8_t bad = 0;
      (void)p::check_device_config(c, &bad);  // any values: no UB in the checks
      break;
    }
    case p::msg::kCommitConfig: {
      p::CommitConfigMsg m;
      check(p::parse_commit_config(pl, n, &m));
      reencode(m, p::encode_commit_config, d);
      break;
    }
    case p::msg::kGetStatus: {
      p::GetStatusMsg m;
      check(p::parse_get_status(pl, n, &m));
      reencode(m, p::encode_get_status, d);
      break;
    }
    case p::msg::kSetMode: {
      p::SetModeMsg m;
      check(p::parse_set_mode(pl, n, &m));
      reencode(m, p::encode_set_mode, d);
      break;
    }
    case p::msg::kSamples: {
      p::SamplesMsg m;
      // The decoder checked the length; the pad bits are the parser's own check.
      if (p::parse_samples(pl, n, &m)) reencode(m, p::encode_samples, d);
      break;
    }
    case p::msg::kHeading: {
      p::HeadingMsg m;
      check(p::parse_heading(pl, n, &m));
      reencode(m, p::encode_heading, d);
      break;
    }
    case p::msg::kGetConfig:
    case p::msg::kSaveConfig:
      check(n == 0);
      break;
    case p::msg::kHelloResp: {
      p::HelloResp m;
      check(p::parse_hello_resp(pl, n, &m));
      reencode(m, p::encode_hello_resp, d);
      break;
    }
    case p::msg::kConfig: {
      p::ConfigMsg m;
      check(p::parse_config(pl, n, &m));
      reencode(m, p::encode_config, d);
      break;
    }
    case p::msg::kAck: {
      p::AckMsg m;
      check(p::parse_ack(pl, n, &m));
      reencode(m, p::encode_ack, d);
      break;
    }
    case p::msg::kNak: {
      p::NakMsg m;
      check(p::parse_nak(pl, n, &m));
      reencode(m, p::encode_nak, d);
      break;
    }
    case p::msg::kStatus: {
      p::StatusPart m;
      check(p::parse_status(pl, n, &m));
      reencode(m, p::encode_status, d);
      break;
    }
    case p::msg::kConfigResult: {
      p::ConfigResultMsg m;
      check(p::parse_config_result(pl, n, &m));
      reencode(m, p::encode_config_result, d);
      break;
    }
    case p::msg::kFrame: {
      p::FrameMsg m;
      check(p::parse_frame(pl, n, &m));
      reencode(m, p::encode_frame, d);
      break;
    }
    default:
      check(false);  // the decoder delivers known types only
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  p::Decoder board(p::kSideBoard);
  p::Decoder host(p::kSideHost);
  uint32_t terminated = 0;  // non-empty frames closed by a 0x00
  bool in_frame = false;
  for (size_t i = 0; i < size; ++i) {
    if (data[i] == 0) {
      if (in_frame) ++terminated;
      in_frame = false;
    } else {
      in_frame = true;
    }
    if (board.push(data[i])) on_message(board);
    if (host.push(data[i])) on_message(host);
  }
  check(counted(board) >= terminated && counted(board) <= terminated + 1);
  check(counted(host) >= terminated && counted(host) <= terminated + 1);
  return 0;
}
