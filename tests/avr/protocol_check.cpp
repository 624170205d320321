// Compiled by avr-g++ (gnu++11, no C++ standard library) for the ATmega2560 to prove that the
// link codec (firmware/core/protocol.hpp with cobs.hpp and crc16.hpp) builds unchanged on the
// target. Every encoder, parser and the decoder are reached through volatile inputs so nothing
// is folded away; avr-size of the ELF is the codec's flash and RAM cost (the firmware itself
// uses only the board-side half). Run by CTest as AvrBuild.ProtocolCompilesForAtmega2560
// (tests/cmake/protocol.cmake).
//
// Run in simavr (AvrRun.ProtocolCyclesInSimavr: `simavr -m atmega2560 -f 16000000
// protocol_check.elf`) it also measures the codec's cost in CPU cycles with Timer1 at the CPU
// clock (interrupts off, the cost of the two timer reads subtracted), prints one line on UART0
// (500000 baud) and halts (sleep with interrupts off ends a simavr run):
//   protocol_cycles push_total=<n> push_max=<n> parse_unpack60=<n> encode_frame=<n>
//   encode_samples=<n>
// push_total: Decoder::push over every byte of a 93-byte SAMPLES frame (60 codes), push_max the
// dearest single byte (the closing 0x00: CRC and checks); parse_unpack60: parse_samples_header
// and unpack_codes of the 60 codes; encode_frame, encode_samples: one wire frame each.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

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
      SetConfigPart part;
      if (parse_set_config(p, n, &part)) sink8 = part.bytes[0];
      ConfigMsg c = ConfigMsg();
      read_device_config(part.bytes, &c.config);
      c.result = check_device_config(c.config, &c.first_bad);
      sink(encode_config(c, seq, tx, sizeof tx));
      break;
    }
    case msg::kCommitConfig: {
      CommitConfigMsg m = {0};
      if (parse_commit_config(p, n, &m)) sink16 = m.crc;
      uint8_t image[kDeviceConfigLen];
      put_device_config(default_device_config(), image);
      const ConfigResultMsg r = {seq, 0, 0, crc16(image, kDeviceConfigLen)};
      sink(encode_config_result(r, seq, tx, sizeof tx));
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
      GetStatusMsg g = {0};
      if (parse_get_status(p, n, &g)) sink8 = g.part;
      uint8_t record[kStatusRecordLen];
      put_status_record(s, record);
      StatusPart sp;
      sp.ref_seq = seq;
      sp.part = 0;
      for (uint8_t i = 0; i < kStatusPartBytes; ++i) sp.bytes[i] = record[i];
      sink(encode_status(sp, seq, tx, sizeof tx));
      const NakMsg k = {board_rx.rejected_type(), board_rx.rejected_seq(), kNakUnknownType, 0};
      sink(encode_nak(k, seq, tx, sizeof tx));
      sink(encode_empty(msg::kGetConfig, seq, tx, sizeof tx));
    }
  }
}

// The host half, for completeness of the size figure and the build check.
static void host_side() {
  HelloReq h = {kProtocolVersion, sink32};
  sink(encode_hello(h, 1, tx, sizeof tx));
  SetConfigPart part;
  part.part = 1;
  for (uint8_t i = 0; i < kConfigPartBytes; ++i) part.bytes[i] = sink8;
  sink(encode_set_config(part, 2, tx, sizeof tx));
  const CommitConfigMsg commit = {sink16};
  sink(encode_commit_config(commit, 2, tx, sizeof tx));
  const GetStatusMsg gs = {1};
  sink(encode_get_status(gs, 2, tx, sizeof tx));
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
  StatusPart st;
  StatusMsg whole;
  ConfigResultMsg cr;
  FrameMsg f;
  SamplesMsg sm;
  if (parse_hello_resp(p, n, &r)) sink8 = r.fw_major;
  if (parse_config(p, n, &c)) sink8 = c.result;
  if (parse_ack(p, n, &a)) sink8 = a.ref_type;
  if (parse_nak(p, n, &k)) sink8 = k.reason;
  if (parse_status(p, n, &st)) {
    uint8_t record[kStatusRecordLen] = {0};
    for (uint8_t i = 0; i < kStatusPartBytes; ++i) record[i] = st.bytes[i];
    read_status_record(record, &whole);
    sink32 = whole.uptime_ms;
  }
  if (parse_config_result(p, n, &cr)) sink16 = cr.crc;
  if (parse_frame(p, n, &f)) sink32 = static_cast<uint32_t>(f.carrier[1].x_um);
  if (parse_samples(p, n, &sm)) sink16 = sm.codes[0];
  SeqGapCounter<uint16_t> g;
  sink16 = g.observe(host_rx.seq());
}

volatile uint8_t run_codec_loop;  // 0: the loop below stays unreached but linked

static void uart_put(char c) {
  while (!(UCSR0A & _BV(UDRE0))) {
  }
  UDR0 = static_cast<uint8_t>(c);
}
static void put_str(const char* t) {
  while (*t) uart_put(*t++);
}
static void put_u32(const char* name, uint32_t v) {
  char d[11];
  uint8_t n = 0;
  do {
    d[n++] = static_cast<char>('0' + v % 10u);
    v /= 10u;
  } while (v != 0);
  put_str(name);
  while (n > 0) uart_put(d[--n]);
}

static inline uint16_t now() {
  return TCNT1;
}

static void measure() {
  UCSR0A = _BV(U2X0);  // 500000 baud: U2X first (simavr recomputes the rate on UBRR0L)
  UBRR0H = 0;
  UBRR0L = 3;
  UCSR0C = static_cast<uint8_t>(_BV(UCSZ01) | _BV(UCSZ00));
  UCSR0B = _BV(TXEN0);
  TCCR1A = 0;
  TCCR1B = _BV(CS10);  // Timer1 at the CPU clock
  cli();
  uint16_t t0 = now();
  uint16_t t1 = now();
  const uint16_t probe = static_cast<uint16_t>(t1 - t0);

  SamplesMsg s;
  s.h.frame_index = 12345;
  s.h.heading_turns = UINT32_C(0x89ABCDEF);
  s.h.lock_bits = 3;
  s.h.count = 60;
  for (uint8_t i = 0; i < 60; ++i) s.codes[i] = static_cast<uint16_t>((i * 347u + 11u) % 1024u);
  uint8_t frame[kMaxWireFrame];
  t0 = now();
  const uint16_t n = encode_samples(s, 7, frame, sizeof frame);
  t1 = now();
  const uint16_t c_encode_samples = static_cast<uint16_t>(t1 - t0 - probe);

  uint32_t push_total = 0;
  uint16_t push_max = 0;
  bool got = false;
  for (uint16_t i = 0; i < n; ++i) {
    const uint8_t b = frame[i];
    t0 = now();
    const bool r = board_rx.push(b);
    t1 = now();
    const uint16_t c = static_cast<uint16_t>(t1 - t0 - probe);
    push_total += c;
    if (c > push_max) push_max = c;
    got = got || r;
  }
  SamplesHeader h = {0, 0, 0, 0};
  uint16_t codes[60];
  t0 = now();
  if (got && parse_samples_header(board_rx.payload(), board_rx.payload_len(), &h)) {
    unpack_codes(board_rx.payload() + kSamplesHeaderBytes, h.count < 60 ? h.count : 60, codes);
  }
  t1 = now();
  const uint16_t c_unpack = static_cast<uint16_t>(t1 - t0 - probe);
  for (uint8_t i = 0; i < 60; ++i) sink16 = codes[i];

  FrameMsg f = FrameMsg();
  f.frame_index = 12345;
  f.timestamp_us = UINT32_C(123456789);
  f.cycles = 15000;
  f.carrier[0].s_phi_q29 = -123456789;
  f.carrier[1].x_um = 1500000;
  t0 = now();
  const uint16_t m = encode_frame(f, 8, tx, sizeof tx);
  t1 = now();
  const uint16_t c_encode_frame = static_cast<uint16_t>(t1 - t0 - probe);
  sink16 = m;

  if (!got || h.count != 60) put_str("protocol_cycles error: the SAMPLES frame did not decode\n");
  put_u32("protocol_cycles push_total=", push_total);
  put_u32(" push_max=", push_max);
  put_u32(" parse_unpack60=", c_unpack);
  put_u32(" encode_frame=", c_encode_frame);
  put_u32(" encode_samples=", c_encode_samples);
  put_str("\n");
  while (!(UCSR0A & _BV(TXC0))) {
  }
}

int main() {
  measure();
  while (run_codec_loop) {
    board_side();
    host_side();
  }
  sleep_enable();
  sleep_cpu();  // interrupts are off: simavr ends the run here
  for (;;) {
  }
}
