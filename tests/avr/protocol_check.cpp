// Compiled by avr-g++ (gnu++11, no C++ standard library) for the ATmega2560 to prove that the
// link codec (firmware/core/protocol.hpp with cobs.hpp and crc16.hpp) builds unchanged on the
// target. Every encoder, parser and the decoder are reached through volatile inputs so nothing
// is folded away; avr-size of the ELF is the codec's flash and RAM cost (the firmware itself
// uses only the board-side half). Run by CTest as AvrBuild.ProtocolCompilesForAtmega2560
// (tests/cmake/protocol.cmake).
#include "firmware/core/protocol.hpp"

using namespace hc::proto;

volatile uint8_t rx_byte;
volatile uint8_t sink8;
volatile uint16_t sink16;
volatile uint32_t sink32;

Decoder board_rx(kSideBoard);
Decoder host_rx(kSideHost);
uint8_t tx[kMaxWireFrame];

static void sink(uint16_t n) {
  sink16 = n;
  for (uint16_t i = 0; i < n; ++i) sink8 = tx[i];
}

static void board_side() {
  if (!board_rx.push(rx_byte)) return;
  const uint8_t* p = board_rx.payload();
  const uint8_t n = board_rx.payload_len();
  const uint16_t seq = board_rx.seq();
  switch (board_rx.type()) {
    case msg::kHello: {
      HelloReq h = {0, 0};
      if (parse_hello(p, n, &h)) sink32 = h.nonce;
      HelloResp r = HelloResp();
      r.nonce = h.nonce;
      r.protocol_version = kProtocolVersion;
      sink(encode_hello_resp(r, seq, tx, sizeof tx));
      break;
    }
    case msg::kSetConfig: {
      ConfigMsg c = ConfigMsg();
      if (parse_set_config(p, n, &c.config)) c.result = check_device_config(c.config, &c.first_bad);
      sink(encode_config(c, seq, tx, sizeof tx));
      break;
    }
    case msg::kSetMode: {
      SetModeMsg m;
      if (parse_set_mode(p, n, &m) && mode_valid(m.mode)) {
        const AckMsg a = {msg::kSetMode, seq};
        sink(encode_ack(a, seq, tx, sizeof tx));
      }
      break;
    }
    case msg::kSamples: {
      SamplesHeader h = {0, 0, 0, 0};
      if (parse_samples_header(p, n, &h)) {
        for (uint8_t i = 0; i < h.count; ++i) sink16 = unpack_code(p + kSamplesHeaderBytes, i);
      }
      FrameMsg f = FrameMsg();
      f.frame_index = h.frame_index;
      f.rx_crc = sat_u16(board_rx.counters().crc);
      sink(encode_frame(f, seq, tx, sizeof tx));
      break;
    }
    case msg::kHeading: {
      HeadingMsg m;
      if (parse_heading(p, n, &m)) sink32 = m.heading_turns;
      break;
    }
    default: {
      StatusMsg s = StatusMsg();
      s.rx_ok = board_rx.counters().ok;
      sink(encode_status(s, seq, tx, sizeof tx));
      const NakMsg k = {board_rx.rejected_type(), board_rx.rejected_seq(), kNakUnknownType, 0};
      sink(encode_nak(k, seq, tx, sizeof tx));
      sink(encode_empty(msg::kGetStatus, seq, tx, sizeof tx));
    }
  }
}

// The host half, for completeness of the size figure and the build check.
static void host_side() {
  HelloReq h = {kProtocolVersion, sink32};
  sink(encode_hello(h, 1, tx, sizeof tx));
  sink(encode_set_config(default_device_config(), 2, tx, sizeof tx));
  SamplesMsg s;
  s.h.frame_index = sink32;
  s.h.heading_turns = sink32;
  s.h.lock_bits = 3;
  s.h.count = 60;
  for (uint8_t i = 0; i < 60; ++i) s.codes[i] = sink16;
  sink(encode_samples(s, 3, tx, sizeof tx));
  if (!host_rx.push(rx_byte)) return;
  const uint8_t* p = host_rx.payload();
  const uint8_t n = host_rx.payload_len();
  HelloResp r;
  ConfigMsg c;
  AckMsg a;
  NakMsg k;
  StatusMsg st;
  FrameMsg f;
  SamplesMsg sm;
  if (parse_hello_resp(p, n, &r)) sink8 = r.fw_major;
  if (parse_config(p, n, &c)) sink8 = c.result;
  if (parse_ack(p, n, &a)) sink8 = a.ref_type;
  if (parse_nak(p, n, &k)) sink8 = k.reason;
  if (parse_status(p, n, &st)) sink32 = st.uptime_ms;
  if (parse_frame(p, n, &f)) sink32 = static_cast<uint32_t>(f.carrier[1].x_um);
  if (parse_samples(p, n, &sm)) sink16 = sm.codes[0];
  SeqGapCounter<uint16_t> g;
  sink16 = g.observe(host_rx.seq());
}

int main() {
  for (;;) {
    board_side();
    host_side();
  }
}
