// The serial link protocol (firmware/core/protocol.hpp, docs/protocol.md): byte-exact wire
// frames of the documented examples, the documented field offsets, a round trip of every message
// with every field checked, and the decoder against corrupted input: each kind of bad frame is
// dropped, lands in exactly its counter, and the next valid frame still decodes.
#include "firmware/core/protocol.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace {

namespace p = hc::proto;
namespace fw = hc::fw;
using Bytes = std::vector<uint8_t>;

Bytes cat(Bytes a, const Bytes& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

template <typename M, typename F>
Bytes wire(F encode, const M& m, uint16_t seq) {
  Bytes out(p::kMaxWireFrame);
  const uint16_t n = encode(m, seq, out.data(), static_cast<uint16_t>(out.size()));
  out.resize(n);
  return out;
}

// What a receiver saw: the messages delivered (type, seq, payload) and its counters.
struct Received {
  uint8_t type;
  uint16_t seq;
  Bytes payload;
};

std::vector<Received> feed(p::Decoder& d, const Bytes& in) {
  std::vector<Received> got;
  for (uint8_t b : in) {
    if (d.push(b))
      got.push_back({d.type(), d.seq(), Bytes(d.payload(), d.payload() + d.payload_len())});
  }
  return got;
}

// The decoder's drop counters as one comparable value.
struct Drops {
  uint32_t crc, truncated, malformed, oversized, unknown_type, bad_length;
  bool operator==(const Drops&) const = default;
};
Drops drops(const p::Decoder& d) {
  const p::RxCounters& c = d.counters();
  return {c.crc, c.truncated, c.malformed, c.oversized, c.unknown_type, c.bad_length};
}
std::ostream& operator<<(std::ostream& os, const Drops& x) {
  return os << "{crc " << x.crc << ", truncated " << x.truncated << ", malformed " << x.malformed
            << ", oversized " << x.oversized << ", unknown_type " << x.unknown_type
            << ", bad_length " << x.bad_length << "}";
}
uint32_t total(const Drops& x) {
  return x.crc + x.truncated + x.malformed + x.oversized + x.unknown_type + x.bad_length;
}

// A raw frame of any type and payload, CRC optionally wrong: for inputs no encoder makes.
Bytes raw_frame(uint8_t type, uint16_t seq, const Bytes& payload, uint16_t crc_xor = 0) {
  Bytes m = {type, static_cast<uint8_t>(seq & 0xFF), static_cast<uint8_t>(seq >> 8)};
  m = cat(m, payload);
  const uint16_t crc =
      static_cast<uint16_t>(p::crc16(m.data(), static_cast<uint16_t>(m.size())) ^ crc_xor);
  m.push_back(static_cast<uint8_t>(crc & 0xFF));
  m.push_back(static_cast<uint8_t>(crc >> 8));
  Bytes out(p::cobs_max_encoded(static_cast<uint16_t>(m.size())));
  out.resize(p::cobs_encode(m.data(), static_cast<uint16_t>(m.size()), out.data(),
                            static_cast<uint16_t>(out.size())));
  return cat(cat({0x00}, out), {0x00});
}

// Distinctive values: every byte of a field differs, signs and extremes appear.
p::DeviceConfig sample_config() {
  p::DeviceConfig c = p::default_device_config();
  int32_t v = -2147483647 - 1;
  for (uint8_t k = 0; k < fw::kCarriers; ++k) {
    fw::AxisCoeffs* ax[2] = {&c.pipeline.cal[k].phi, &c.pipeline.cal[k].psi};
    for (auto* a : ax) {
      for (int32_t* f : {&a->a1, &a->a2, &a->a3, &a->a4, &a->b}) {
        *f = v;
        v = static_cast<int32_t>(v / 3 + 0x01234567);
      }
    }
  }
  c.pipeline.z_um = 2000123;
  c.pipeline.min_sum = 0xBEEF;
  c.pipeline.sat_code = 1000;
  c.pipeline.expected_count = 12;
  c.boot_mode = p::kModeLive;
  for (uint8_t i = 0; i < fw::kChannels; ++i) c.adc_input[i] = static_cast<uint8_t>(15 - i);
  c.lock_pin[0] = 54;
  c.lock_pin[1] = p::kLockPinNone;
  c.lock_active_high = 0x02;
  c.heading_source = p::kHeadingFromHost;
  c.heading_fixed_turns = 0xC0FFEE01u;
  return c;
}

void expect_config_eq(const p::DeviceConfig& a, const p::DeviceConfig& b) {
  for (uint8_t k = 0; k < fw::kCarriers; ++k) {
    const fw::AxisCoeffs* x[2] = {&a.pipeline.cal[k].phi, &a.pipeline.cal[k].psi};
    const fw::AxisCoeffs* y[2] = {&b.pipeline.cal[k].phi, &b.pipeline.cal[k].psi};
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(x[i]->a1, y[i]->a1);
      EXPECT_EQ(x[i]->a2, y[i]->a2);
      EXPECT_EQ(x[i]->a3, y[i]->a3);
      EXPECT_EQ(x[i]->a4, y[i]->a4);
      EXPECT_EQ(x[i]->b, y[i]->b);
    }
  }
  EXPECT_EQ(a.pipeline.z_um, b.pipeline.z_um);
  EXPECT_EQ(a.pipeline.min_sum, b.pipeline.min_sum);
  EXPECT_EQ(a.pipeline.sat_code, b.pipeline.sat_code);
  EXPECT_EQ(a.pipeline.expected_count, b.pipeline.expected_count);
  EXPECT_EQ(a.boot_mode, b.boot_mode);
  for (uint8_t i = 0; i < fw::kChannels; ++i) EXPECT_EQ(a.adc_input[i], b.adc_input[i]);
  for (uint8_t k = 0; k < fw::kCarriers; ++k) EXPECT_EQ(a.lock_pin[k], b.lock_pin[k]);
  EXPECT_EQ(a.lock_active_high, b.lock_active_high);
  EXPECT_EQ(a.heading_source, b.heading_source);
  EXPECT_EQ(a.heading_fixed_turns, b.heading_fixed_turns);
}

p::FrameMsg sample_frame() {
  p::FrameMsg f{};
  f.frame_index = 0x01020304u;
  f.timestamp_us = 0xFFFFFFF0u;
  f.cycles = 15999;
  f.fifo_level = 0x0A0B;
  f.mode = p::kModeHilRealtime;
  f.frame_flags = p::kFrameUnderrun | p::kFrameTxDrop;
  f.heading_turns = 0x80000001u;
  f.rx_crc = 1;
  f.rx_framing = 2;
  f.rx_rejected = 3;
  f.block_gaps = 0xFFFF;
  f.fifo_underruns = 0x1234;
  f.tx_drops = 0x8000;
  f.carrier[0] = {fw::kFlagWeak | fw::kFlagUnlocked, -536870912, 536870912, -2147483647 - 1,
                  2147483647};
  f.carrier[1] = {fw::kFlagOverflow, 12345678, -87654321, -1500000, 1};
  return f;
}

p::SamplesMsg sample_block(uint32_t index, uint8_t count) {
  p::SamplesMsg m{};
  m.h.frame_index = index;
  m.h.heading_turns = 0x12345678u + index;
  m.h.lock_bits = 0x02;
  m.h.count = count;
  for (uint8_t i = 0; i < count; ++i)
    m.codes[i] = static_cast<uint16_t>((i * 347u + index) % 1024u);
  return m;
}

// ---------------------------------------------------------------------------------------------
// Byte-exact wire frames (docs/protocol.md §6, computed independently of this code)
// ---------------------------------------------------------------------------------------------
TEST(ProtocolTest, AckWireFrameMatchesTheDocumentedExample) {
  EXPECT_EQ(wire(p::encode_ack, p::AckMsg{0x05, 0x0102}, 7),
            (Bytes{0x00, 0x03, 0x83, 0x07, 0x06, 0x05, 0x02, 0x01, 0xB7, 0xEE, 0x00}));
}

TEST(ProtocolTest, HelloWireFrameMatchesTheDocumentedExample) {
  EXPECT_EQ(
      wire(p::encode_hello, p::HelloReq{1, 0xDEADBEEFu}, 0),
      (Bytes{0x00, 0x02, 0x01, 0x01, 0x02, 0x01, 0x07, 0xEF, 0xBE, 0xAD, 0xDE, 0x9A, 0x42, 0x00}));
}

TEST(ProtocolTest, HeadingWireFrameMatchesTheDocumentedExample) {
  EXPECT_EQ(wire(p::encode_heading, p::HeadingMsg{0x11223344u}, 0x0102),
            (Bytes{0x00, 0x0A, 0x07, 0x02, 0x01, 0x44, 0x33, 0x22, 0x11, 0x97, 0x93, 0x00}));
}

TEST(ProtocolTest, SamplesPackTenBitCodesLittleEndianLsbFirst) {
  p::SamplesMsg m{};
  m.h.count = 4;
  m.codes[0] = 0x3FF;
  m.codes[1] = 0x000;
  m.codes[2] = 0x155;
  m.codes[3] = 0x2AA;
  const Bytes w = wire(p::encode_samples, m, 0);
  p::Decoder d(p::kSideBoard);
  const auto got = feed(d, w);
  ASSERT_EQ(got.size(), 1u);
  ASSERT_EQ(got[0].payload.size(), 15u);
  EXPECT_EQ(Bytes(got[0].payload.begin() + 10, got[0].payload.end()),
            (Bytes{0xFF, 0x03, 0x50, 0x95, 0xAA}));
}

// The payload offsets of docs/protocol.md's FRAME table.
TEST(ProtocolTest, FramePayloadHoldsFieldsAtTheDocumentedOffsets) {
  p::Decoder d(p::kSideHost);
  const auto got = feed(d, wire(p::encode_frame, sample_frame(), 3));
  ASSERT_EQ(got.size(), 1u);
  const Bytes& pl = got[0].payload;
  ASSERT_EQ(pl.size(), 66u);
  EXPECT_EQ(p::get_u32(&pl[0]), 0x01020304u);
  EXPECT_EQ(p::get_u32(&pl[4]), 0xFFFFFFF0u);
  EXPECT_EQ(p::get_u32(&pl[8]), 15999u);
  EXPECT_EQ(p::get_u16(&pl[12]), 0x0A0B);
  EXPECT_EQ(pl[14], p::kModeHilRealtime);
  EXPECT_EQ(pl[15], p::kFrameUnderrun | p::kFrameTxDrop);
  EXPECT_EQ(p::get_u32(&pl[16]), 0x80000001u);
  EXPECT_EQ(p::get_u16(&pl[26]), 0xFFFF);
  EXPECT_EQ(p::get_u16(&pl[30]), 0x8000);
  EXPECT_EQ(pl[32], fw::kFlagWeak | fw::kFlagUnlocked);
  EXPECT_EQ(p::get_i32(&pl[33]), -536870912);
  EXPECT_EQ(p::get_i32(&pl[41]), -2147483647 - 1);
  EXPECT_EQ(pl[49], fw::kFlagOverflow);
  EXPECT_EQ(p::get_i32(&pl[58]), -1500000);
  EXPECT_EQ(p::get_i32(&pl[62]), 1);
}

// docs/protocol.md's DeviceConfig table: the image, and SET_CONFIG part k carrying its bytes
// 26 k .. 26 k + 25 after the part index.
TEST(ProtocolTest, SetConfigPayloadHoldsFieldsAtTheDocumentedOffsets) {
  const p::DeviceConfig c = sample_config();
  Bytes pl(p::kDeviceConfigLen);
  p::put_device_config(c, pl.data());
  for (uint8_t k = 0; k < p::kConfigParts; ++k) {
    p::SetConfigPart part{};
    part.part = k;
    std::copy_n(pl.data() + 26 * k, 26, part.bytes);
    p::Decoder d(p::kSideBoard);
    const auto got = feed(d, wire(p::encode_set_config, part, 0));
    ASSERT_EQ(got.size(), 1u);
    ASSERT_EQ(got[0].payload.size(), 27u);
    EXPECT_EQ(got[0].payload[0], k);
    EXPECT_EQ(Bytes(got[0].payload.begin() + 1, got[0].payload.end()),
              Bytes(pl.begin() + 26 * k, pl.begin() + 26 * k + 26));
  }
  EXPECT_EQ(p::get_i32(&pl[0]), c.pipeline.cal[0].phi.a1);
  EXPECT_EQ(p::get_i32(&pl[36]), c.pipeline.cal[0].psi.b);
  EXPECT_EQ(p::get_i32(&pl[40]), c.pipeline.cal[1].phi.a1);
  EXPECT_EQ(p::get_i32(&pl[76]), c.pipeline.cal[1].psi.b);
  EXPECT_EQ(p::get_i32(&pl[80]), 2000123);
  EXPECT_EQ(p::get_u16(&pl[84]), 0xBEEF);
  EXPECT_EQ(p::get_u16(&pl[86]), 1000);
  EXPECT_EQ(pl[88], 12);
  EXPECT_EQ(pl[89], p::kModeLive);
  EXPECT_EQ(pl[90], 15);
  EXPECT_EQ(pl[95], 10);
  EXPECT_EQ(pl[96], 54);
  EXPECT_EQ(pl[97], 0xFF);
  EXPECT_EQ(pl[98], 0x02);
  EXPECT_EQ(pl[99], p::kHeadingFromHost);
  EXPECT_EQ(p::get_u32(&pl[100]), 0xC0FFEE01u);
}

TEST(ProtocolTest, LittleEndianSignedFieldsCoverTheWholeInt32Range) {
  for (int32_t v : {-2147483647 - 1, -2147483647, -65536, -1, 0, 1, 255, 65535, 2147483647}) {
    uint8_t b[4];
    const uint32_t u = p::i32_bits(v);
    for (int i = 0; i < 4; ++i) b[i] = static_cast<uint8_t>(u >> (8 * i));
    EXPECT_EQ(p::get_i32(b), v);
    EXPECT_EQ(u, static_cast<uint32_t>(v)) << "two's complement";
  }
}

// The sizes docs/protocol.md's link budget is computed from.
TEST(ProtocolTest, WireFrameSizesOfTheLinkBudget) {
  EXPECT_EQ(wire(p::encode_frame, sample_frame(), 0).size(), 74u) << "FRAME: 1 + 72 + 1";
  EXPECT_EQ(wire(p::encode_samples, sample_block(0, 60), 0).size(), 93u) << "SAMPLES, 60 codes";
  p::SamplesMsg full = sample_block(0, p::kMaxBlockCodes);
  for (auto& c : full.codes) c = 1023;
  EXPECT_EQ(wire(p::encode_samples, full, 0xFFFF).size(), p::kMaxWireFrame);
  EXPECT_EQ(p::kMaxWireFrame, 138);
}

// ---------------------------------------------------------------------------------------------
// Round trips: every message, every field
// ---------------------------------------------------------------------------------------------
template <typename M, typename E>
Received one(E encode, const M& m, uint16_t seq, uint8_t side) {
  p::Decoder d(side);
  const Bytes w = wire(encode, m, seq);
  EXPECT_FALSE(w.empty());
  std::vector<Received> got;
  for (size_t i = 0; i < w.size(); ++i) {
    const bool ready = d.push(w[i]);
    EXPECT_EQ(ready, i + 1 == w.size()) << "a message is complete only at its closing 0x00";
    if (ready)
      got.push_back({d.type(), d.seq(), Bytes(d.payload(), d.payload() + d.payload_len())});
  }
  EXPECT_EQ(got.size(), 1u);
  EXPECT_EQ(d.counters().ok, 1u);
  EXPECT_EQ(total(drops(d)), 0u);
  return got.empty() ? Received{0, 0, {}} : got[0];
}

TEST(ProtocolTest, HelloRoundTrips) {
  const Received r = one(p::encode_hello, p::HelloReq{0xA1B2, 0x89ABCDEFu}, 0xFFFF, p::kSideBoard);
  EXPECT_EQ(r.type, p::msg::kHello);
  EXPECT_EQ(r.seq, 0xFFFF);
  p::HelloReq m{};
  ASSERT_TRUE(p::parse_hello(r.payload.data(), static_cast<uint16_t>(r.payload.size()), &m));
  EXPECT_EQ(m.protocol_version, 0xA1B2);
  EXPECT_EQ(m.nonce, 0x89ABCDEFu);
}

TEST(ProtocolTest, HelloRespRoundTrips) {
  p::HelloResp in{};
  in.nonce = 0x01020304u;
  in.protocol_version = p::kProtocolVersion;
  in.fw_major = 1;
  in.fw_minor = 22;
  in.fw_patch = 255;
  for (uint8_t i = 0; i < p::kBuildIdBytes; ++i)
    in.build_id[i] = static_cast<uint8_t>("g1a2b3c4 2026-12"[i]);
  in.eeprom_status = p::kEepromBadCrc;
  in.mode = p::kModeHilLockstep;
  in.reset_flags = 0x08;
  in.max_block_codes = p::kMaxBlockCodes;
  in.fifo_capacity = 0x0168;
  const Received r = one(p::encode_hello_resp, in, 0, p::kSideHost);
  EXPECT_EQ(r.type, p::msg::kHelloResp);
  p::HelloResp m{};
  ASSERT_TRUE(p::parse_hello_resp(r.payload.data(), static_cast<uint16_t>(r.payload.size()), &m));
  EXPECT_EQ(m.nonce, in.nonce);
  EXPECT_EQ(m.protocol_version, in.protocol_version);
  EXPECT_EQ(m.fw_major, 1);
  EXPECT_EQ(m.fw_minor, 22);
  EXPECT_EQ(m.fw_patch, 255);
  for (uint8_t i = 0; i < p::kBuildIdBytes; ++i) EXPECT_EQ(m.build_id[i], in.build_id[i]);
  EXPECT_EQ(m.eeprom_status, p::kEepromBadCrc);
  EXPECT_EQ(m.mode, p::kModeHilLockstep);
  EXPECT_EQ(m.reset_flags, 0x08);
  EXPECT_EQ(m.max_block_codes, p::kMaxBlockCodes);
  EXPECT_EQ(m.fifo_capacity, 0x0168);
}

TEST(ProtocolTest, SetConfigRoundTrips) {
  const p::DeviceConfig c = sample_config();
  uint8_t image[p::kDeviceConfigLen];
  p::put_device_config(c, image);
  p::DeviceConfig back{};
  p::read_device_config(image, &back);
  expect_config_eq(back, c);
  p::SetConfigPart in{};
  in.part = 3;
  std::copy_n(image + 78, 26, in.bytes);
  const Received r = one(p::encode_set_config, in, 9, p::kSideBoard);
  EXPECT_EQ(r.type, p::msg::kSetConfig);
  p::SetConfigPart m{};
  ASSERT_TRUE(p::parse_set_config(r.payload.data(), static_cast<uint16_t>(r.payload.size()), &m));
  EXPECT_EQ(m.part, 3);
  EXPECT_TRUE(std::equal(m.bytes, m.bytes + 26, image + 78));
}

TEST(ProtocolTest, CommitConfigAndItsResultRoundTrip) {
  const Received r = one(p::encode_commit_config, p::CommitConfigMsg{0xBEEF}, 3, p::kSideBoard);
  EXPECT_EQ(r.type, p::msg::kCommitConfig);
  EXPECT_EQ(r.payload, (Bytes{0xEF, 0xBE}));
  const p::ConfigResultMsg in{0x1234, p::kCheckBadLockPin, 1, 0xCAFE};
  const Received q = one(p::encode_config_result, in, 4, p::kSideHost);
  EXPECT_EQ(q.type, p::msg::kConfigResult);
  EXPECT_EQ(q.payload, (Bytes{0x34, 0x12, p::kCheckBadLockPin, 1, 0xFE, 0xCA}));
  p::ConfigResultMsg m{};
  ASSERT_TRUE(
      p::parse_config_result(q.payload.data(), static_cast<uint16_t>(q.payload.size()), &m));
  EXPECT_EQ(m.ref_seq, 0x1234);
  EXPECT_EQ(m.result, p::kCheckBadLockPin);
  EXPECT_EQ(m.first_bad, 1);
  EXPECT_EQ(m.crc, 0xCAFE);
}

TEST(ProtocolTest, ConfigRoundTripsWithTheCheckResult) {
  p::ConfigMsg in{};
  in.result = fw::kCheckOutputOverflow;
  in.first_bad = 1;
  in.config = sample_config();
  const Received r = one(p::encode_config, in, 10, p::kSideHost);
  EXPECT_EQ(r.type, p::msg::kConfig);
  p::ConfigMsg m{};
  ASSERT_TRUE(p::parse_config(r.payload.data(), static_cast<uint16_t>(r.payload.size()), &m));
  EXPECT_EQ(m.result, fw::kCheckOutputOverflow);
  EXPECT_EQ(m.first_bad, 1);
  expect_config_eq(m.config, in.config);
}

TEST(ProtocolTest, EmptyRequestsRoundTrip) {
  for (uint8_t t : {p::msg::kGetConfig, p::msg::kSaveConfig}) {
    const Received r = one([t](uint8_t, uint16_t seq, uint8_t* out,
                               uint16_t cap) { return p::encode_empty(t, seq, out, cap); },
                           uint8_t{0}, 0x4242, p::kSideBoard);
    EXPECT_EQ(r.type, t);
    EXPECT_EQ(r.seq, 0x4242);
    EXPECT_TRUE(r.payload.empty());
  }
}

TEST(ProtocolTest, SetModeRoundTrips) {
  const Received r = one(p::encode_set_mode, p::SetModeMsg{p::kModeHilRealtime, p::kSetModeReset},
                         1, p::kSideBoard);
  EXPECT_EQ(r.type, p::msg::kSetMode);
  p::SetModeMsg m{};
  ASSERT_TRUE(p::parse_set_mode(r.payload.data(), static_cast<uint16_t>(r.payload.size()), &m));
  EXPECT_EQ(m.mode, p::kModeHilRealtime);
  EXPECT_EQ(m.flags, p::kSetModeReset);
}

TEST(ProtocolTest, SamplesRoundTripForEveryCount) {
  for (uint8_t n = 0; n <= p::kMaxBlockCodes; ++n) {
    const p::SamplesMsg in = sample_block(0xFEDCBA98u, n);
    const Received r = one(p::encode_samples, in, n, p::kSideBoard);
    EXPECT_EQ(r.type, p::msg::kSamples);
    EXPECT_EQ(r.payload.size(), 10u + (10u * n + 7u) / 8u);
    p::SamplesMsg m{};
    ASSERT_TRUE(p::parse_samples(r.payload.data(), static_cast<uint16_t>(r.payload.size()), &m));
    EXPECT_EQ(m.h.frame_index, in.h.frame_index);
    EXPECT_EQ(m.h.heading_turns, in.h.heading_turns);
    EXPECT_EQ(m.h.lock_bits, in.h.lock_bits);
    EXPECT_EQ(m.h.count, n);
    for (uint8_t i = 0; i < n; ++i) EXPECT_EQ(m.codes[i], in.codes[i]) << "code " << int(i);
  }
}

TEST(ProtocolTest, UnpackCodesEqualsUnpackCodeForEveryCount) {
  for (uint8_t n = 0; n <= p::kMaxBlockCodes; ++n) {
    const p::SamplesMsg in = sample_block(n * 7919u, n);
    const Bytes w = wire(p::encode_samples, in, 0);
    p::Decoder d(p::kSideBoard);
    const auto got = feed(d, w);
    ASSERT_EQ(got.size(), 1u);
    uint16_t all[p::kMaxBlockCodes] = {};
    p::unpack_codes(got[0].payload.data() + p::kSamplesHeaderBytes, n, all);
    for (uint8_t i = 0; i < n; ++i) {
      EXPECT_EQ(all[i], p::unpack_code(got[0].payload.data() + p::kSamplesHeaderBytes, i));
      EXPECT_EQ(all[i], in.codes[i]);
    }
  }
}

TEST(ProtocolTest, SamplesOf60CodesTake75Bytes) {
  EXPECT_EQ(p::samples_payload_len(60), 85);
}

TEST(ProtocolTest, HeadingRoundTrips) {
  const Received r = one(p::encode_heading, p::HeadingMsg{0xFFFFFFFFu}, 2, p::kSideBoard);
  p::HeadingMsg m{};
  ASSERT_TRUE(p::parse_heading(r.payload.data(), static_cast<uint16_t>(r.payload.size()), &m));
  EXPECT_EQ(r.type, p::msg::kHeading);
  EXPECT_EQ(m.heading_turns, 0xFFFFFFFFu);
}

TEST(ProtocolTest, AckAndNakRoundTrip) {
  const Received a = one(p::encode_ack, p::AckMsg{p::msg::kSaveConfig, 0xABCD}, 5, p::kSideHost);
  p::AckMsg am{};
  ASSERT_TRUE(p::parse_ack(a.payload.data(), static_cast<uint16_t>(a.payload.size()), &am));
  EXPECT_EQ(a.type, p::msg::kAck);
  EXPECT_EQ(am.ref_type, p::msg::kSaveConfig);
  EXPECT_EQ(am.ref_seq, 0xABCD);
  const Received n =
      one(p::encode_nak, p::NakMsg{p::msg::kSetMode, 0x1234, p::kNakBadValue, 0}, 6, p::kSideHost);
  p::NakMsg nm{};
  ASSERT_TRUE(p::parse_nak(n.payload.data(), static_cast<uint16_t>(n.payload.size()), &nm));
  EXPECT_EQ(n.type, p::msg::kNak);
  EXPECT_EQ(nm.ref_type, p::msg::kSetMode);
  EXPECT_EQ(nm.ref_seq, 0x1234);
  EXPECT_EQ(nm.reason, p::kNakBadValue);
  EXPECT_EQ(nm.detail, 0);
}

TEST(ProtocolTest, StatusRoundTrips) {
  p::StatusMsg in{};
  uint32_t* fields[] = {&in.uptime_ms,       &in.frames_sent,    &in.blocks_received,
                        &in.max_cycles,      &in.rx_ok,          &in.rx_crc,
                        &in.rx_truncated,    &in.rx_malformed,   &in.rx_oversized,
                        &in.rx_unknown_type, &in.rx_bad_length,  &in.block_gaps,
                        &in.fifo_underruns,  &in.fifo_overflows, &in.tx_drops,
                        &in.rx_overruns,     &in.heading_ignored};
  uint32_t v = 0x01010101u;
  for (uint32_t* f : fields) {
    *f = v;
    v += 0x01020304u;
  }
  in.mode = p::kModeLive;
  in.eeprom_status = p::kEepromBlank;
  in.fifo_level = 300;
  uint8_t record[p::kStatusRecordLen];
  p::put_status_record(in, record);
  Bytes got;  // the record as the two STATUS halves bring it back
  for (uint8_t part = 0; part < p::kStatusParts; ++part) {
    const Received g = one(p::encode_get_status, p::GetStatusMsg{part}, 76, p::kSideBoard);
    EXPECT_EQ(g.type, p::msg::kGetStatus);
    EXPECT_EQ(g.payload, Bytes{part});
    p::StatusPart sp{};
    sp.ref_seq = 76;
    sp.part = part;
    std::copy_n(record + 36 * part, 36, sp.bytes);
    const Received r = one(p::encode_status, sp, 77, p::kSideHost);
    EXPECT_EQ(r.type, p::msg::kStatus);
    ASSERT_EQ(r.payload.size(), 39u);
    EXPECT_EQ(p::get_u16(&r.payload[0]), 76);
    EXPECT_EQ(r.payload[2], part);
    p::StatusPart back{};
    ASSERT_TRUE(p::parse_status(r.payload.data(), static_cast<uint16_t>(r.payload.size()), &back));
    got.insert(got.end(), back.bytes, back.bytes + 36);
  }
  ASSERT_EQ(got.size(), 72u);
  p::StatusMsg m{};
  p::read_status_record(got.data(), &m);
  const Bytes& rec = got;
  EXPECT_EQ(m.uptime_ms, in.uptime_ms);
  EXPECT_EQ(m.mode, p::kModeLive);
  EXPECT_EQ(m.eeprom_status, p::kEepromBlank);
  EXPECT_EQ(m.fifo_level, 300);
  EXPECT_EQ(m.frames_sent, in.frames_sent);
  EXPECT_EQ(m.blocks_received, in.blocks_received);
  EXPECT_EQ(m.max_cycles, in.max_cycles);
  EXPECT_EQ(m.rx_ok, in.rx_ok);
  EXPECT_EQ(m.rx_crc, in.rx_crc);
  EXPECT_EQ(m.rx_truncated, in.rx_truncated);
  EXPECT_EQ(m.rx_malformed, in.rx_malformed);
  EXPECT_EQ(m.rx_oversized, in.rx_oversized);
  EXPECT_EQ(m.rx_unknown_type, in.rx_unknown_type);
  EXPECT_EQ(m.rx_bad_length, in.rx_bad_length);
  EXPECT_EQ(m.block_gaps, in.block_gaps);
  EXPECT_EQ(m.fifo_underruns, in.fifo_underruns);
  EXPECT_EQ(m.fifo_overflows, in.fifo_overflows);
  EXPECT_EQ(m.rx_overruns, in.rx_overruns);
  EXPECT_EQ(m.heading_ignored, in.heading_ignored);
  EXPECT_EQ(p::get_u32(&rec[8]), in.frames_sent);  // docs/protocol.md §5 offsets
  EXPECT_EQ(p::get_u32(&rec[64]), in.rx_overruns);
  EXPECT_EQ(p::get_u32(&rec[68]), in.heading_ignored);
  EXPECT_EQ(m.tx_drops, in.tx_drops);
}

TEST(ProtocolTest, FrameRoundTrips) {
  const p::FrameMsg in = sample_frame();
  const Received r = one(p::encode_frame, in, 0x8001, p::kSideHost);
  EXPECT_EQ(r.type, p::msg::kFrame);
  EXPECT_EQ(r.seq, 0x8001);
  p::FrameMsg m{};
  ASSERT_TRUE(p::parse_frame(r.payload.data(), static_cast<uint16_t>(r.payload.size()), &m));
  EXPECT_EQ(m.frame_index, in.frame_index);
  EXPECT_EQ(m.timestamp_us, in.timestamp_us);
  EXPECT_EQ(m.cycles, in.cycles);
  EXPECT_EQ(m.fifo_level, in.fifo_level);
  EXPECT_EQ(m.mode, in.mode);
  EXPECT_EQ(m.frame_flags, in.frame_flags);
  EXPECT_EQ(m.heading_turns, in.heading_turns);
  EXPECT_EQ(m.rx_crc, in.rx_crc);
  EXPECT_EQ(m.rx_framing, in.rx_framing);
  EXPECT_EQ(m.rx_rejected, in.rx_rejected);
  EXPECT_EQ(m.block_gaps, in.block_gaps);
  EXPECT_EQ(m.fifo_underruns, in.fifo_underruns);
  EXPECT_EQ(m.tx_drops, in.tx_drops);
  for (int k = 0; k < fw::kCarriers; ++k) {
    EXPECT_EQ(m.carrier[k].flags, in.carrier[k].flags);
    EXPECT_EQ(m.carrier[k].s_phi_q29, in.carrier[k].s_phi_q29);
    EXPECT_EQ(m.carrier[k].s_psi_q29, in.carrier[k].s_psi_q29);
    EXPECT_EQ(m.carrier[k].x_um, in.carrier[k].x_um);
    EXPECT_EQ(m.carrier[k].y_um, in.carrier[k].y_um);
  }
}

TEST(ProtocolTest, CarrierResultTakesThePipelineOutput) {
  fw::CarrierOutput o{};
  o.s_phi_q29 = -5;
  o.s_psi_q29 = 6;
  o.x_um = -7;
  o.y_um = 8;
  o.xs_um = 99;
  o.flags = fw::kFlagSaturated;
  const p::CarrierResult r = p::carrier_result(o);
  EXPECT_EQ(r.s_phi_q29, -5);
  EXPECT_EQ(r.s_psi_q29, 6);
  EXPECT_EQ(r.x_um, -7);
  EXPECT_EQ(r.y_um, 8);
  EXPECT_EQ(r.flags, fw::kFlagSaturated);
}

// ---------------------------------------------------------------------------------------------
// Encoder limits
// ---------------------------------------------------------------------------------------------
TEST(ProtocolTest, EncodeReturnsZeroWhenTheBufferIsTooSmall) {
  const Bytes full = wire(p::encode_frame, sample_frame(), 1);
  Bytes out(full.size());
  for (uint16_t cap = 0; cap < full.size(); ++cap) {
    EXPECT_EQ(p::encode_frame(sample_frame(), 1, out.data(), cap), 0) << cap;
  }
  EXPECT_EQ(p::encode_frame(sample_frame(), 1, out.data(), static_cast<uint16_t>(out.size())),
            full.size());
  EXPECT_EQ(out, full);
}

TEST(ProtocolTest, EncodeSamplesRefusesCodesAbove1023AndTooManyCodes) {
  p::SamplesMsg m = sample_block(1, 60);
  m.codes[59] = 1024;
  Bytes out(p::kMaxWireFrame);
  EXPECT_EQ(p::encode_samples(m, 0, out.data(), p::kMaxWireFrame), 0);
  m = sample_block(1, 60);
  m.h.count = p::kMaxBlockCodes + 1;
  EXPECT_EQ(p::encode_samples(m, 0, out.data(), p::kMaxWireFrame), 0);
}

// ---------------------------------------------------------------------------------------------
// Parsers' own checks
// ---------------------------------------------------------------------------------------------
TEST(ProtocolTest, ParsersRejectEveryOtherLength) {
  Bytes buf(p::kMaxPayload + 1, 0);
  for (uint16_t len = 0; len <= p::kMaxPayload; ++len) {
    p::HelloReq a;
    p::HelloResp b;
    p::SetConfigPart c;
    p::ConfigMsg d;
    p::CommitConfigMsg cc;
    p::ConfigResultMsg cr;
    p::GetStatusMsg gs;
    p::SetModeMsg e;
    p::HeadingMsg f;
    p::AckMsg g;
    p::NakMsg h;
    p::StatusPart i;
    p::FrameMsg j;
    EXPECT_EQ(p::parse_hello(buf.data(), len, &a), len == 6);
    EXPECT_EQ(p::parse_hello_resp(buf.data(), len, &b), len == 31);
    EXPECT_EQ(p::parse_set_config(buf.data(), len, &c), len == 27);
    EXPECT_EQ(p::parse_commit_config(buf.data(), len, &cc), len == 2);
    EXPECT_EQ(p::parse_config_result(buf.data(), len, &cr), len == 6);
    EXPECT_EQ(p::parse_get_status(buf.data(), len, &gs), len == 1);
    EXPECT_EQ(p::parse_config(buf.data(), len, &d), len == 106);
    EXPECT_EQ(p::parse_set_mode(buf.data(), len, &e), len == 2);
    EXPECT_EQ(p::parse_heading(buf.data(), len, &f), len == 4);
    EXPECT_EQ(p::parse_ack(buf.data(), len, &g), len == 3);
    EXPECT_EQ(p::parse_nak(buf.data(), len, &h), len == 5);
    EXPECT_EQ(p::parse_status(buf.data(), len, &i), len == 39);
    EXPECT_EQ(p::parse_frame(buf.data(), len, &j), len == 66);
  }
}

TEST(ProtocolTest, ParseSamplesChecksCountLengthAndPadBits) {
  Bytes pl(10 + 75, 0);
  pl[9] = 60;
  p::SamplesMsg m{};
  EXPECT_TRUE(p::parse_samples(pl.data(), 85, &m));
  EXPECT_FALSE(p::parse_samples(pl.data(), 84, &m)) << "one byte short";
  pl[9] = 61;  // needs 10 + 77
  EXPECT_FALSE(p::parse_samples(pl.data(), 85, &m));
  pl.resize(87, 0);
  EXPECT_TRUE(p::parse_samples(pl.data(), 87, &m));
  pl[86] = 0x04;  // 610 bits: the last byte holds 2 code bits and 6 pad bits
  EXPECT_FALSE(p::parse_samples(pl.data(), 87, &m)) << "pad bit set";
  pl[86] = 0x03;
  EXPECT_TRUE(p::parse_samples(pl.data(), 87, &m));
  EXPECT_EQ(m.codes[60], 0x300);
  Bytes big(10 + 122, 0);
  big[9] = p::kMaxBlockCodes + 1;
  EXPECT_FALSE(p::parse_samples(big.data(), static_cast<uint16_t>(big.size()), &m));
}

TEST(ProtocolTest, CheckDeviceConfigNamesTheBadField) {
  uint8_t bad = 99;
  EXPECT_EQ(p::check_device_config(p::default_device_config(), &bad), fw::kCheckOk);
  EXPECT_EQ(p::check_device_config(sample_config(), &bad), fw::kCheckOk);
  p::DeviceConfig c = p::default_device_config();
  c.pipeline.z_um = 0;
  EXPECT_EQ(p::check_device_config(c, &bad), fw::kCheckBadHeight) << "fw::check_config first";
  c = p::default_device_config();
  c.boot_mode = 4;
  EXPECT_EQ(p::check_device_config(c, &bad), p::kCheckBadMode);
  c = p::default_device_config();
  c.adc_input[4] = 16;
  EXPECT_EQ(p::check_device_config(c, &bad), p::kCheckBadAdcInput);
  EXPECT_EQ(bad, 4);
  c = p::default_device_config();
  c.lock_pin[1] = 1;
  EXPECT_EQ(p::check_device_config(c, &bad), p::kCheckBadLockPin);
  EXPECT_EQ(bad, 1);
  c.lock_pin[1] = 70;
  EXPECT_EQ(p::check_device_config(c, &bad), p::kCheckBadLockPin);
  c.lock_pin[1] = 69;
  EXPECT_EQ(p::check_device_config(c, &bad), fw::kCheckOk);
  c.heading_source = 2;
  EXPECT_EQ(p::check_device_config(c, &bad), p::kCheckBadHeadingSource);
}

// ---------------------------------------------------------------------------------------------
// The decoder against bad input
// ---------------------------------------------------------------------------------------------
TEST(ProtocolTest, EverySingleBitFlipOfEveryMessageIsDroppedAndTheNextFrameDecodes) {
  p::HelloResp hr{};
  hr.nonce = 0x55AA55AAu;
  hr.protocol_version = 1;
  p::StatusPart st{};
  st.ref_seq = 5;
  st.bytes[0] = 0x40;
  st.bytes[20] = 3;
  p::SetConfigPart part{};
  part.part = 2;
  for (uint8_t i = 0; i < p::kConfigPartBytes; ++i) part.bytes[i] = static_cast<uint8_t>(i * 7);
  p::ConfigMsg cm{};
  cm.config = sample_config();
  struct Case {
    uint8_t side;
    Bytes w;
  };
  const std::vector<Case> cases = {
      {p::kSideBoard, wire(p::encode_hello, p::HelloReq{1, 0x01000000u}, 0)},
      {p::kSideBoard, wire(p::encode_set_config, part, 1)},
      {p::kSideBoard, wire(p::encode_commit_config, p::CommitConfigMsg{0x0100}, 12)},
      {p::kSideBoard, wire(p::encode_set_mode, p::SetModeMsg{1, 0}, 2)},
      {p::kSideBoard, wire(p::encode_samples, sample_block(7, 60), 3)},
      {p::kSideBoard, wire(p::encode_heading, p::HeadingMsg{0}, 4)},
      {p::kSideBoard, wire(p::encode_get_status, p::GetStatusMsg{1}, 5)},
      {p::kSideHost, wire(p::encode_hello_resp, hr, 6)},
      {p::kSideHost, wire(p::encode_config, cm, 7)},
      {p::kSideHost, wire(p::encode_ack, p::AckMsg{1, 2}, 8)},
      {p::kSideHost, wire(p::encode_nak, p::NakMsg{1, 2, 3, 4}, 9)},
      {p::kSideHost, wire(p::encode_status, st, 10)},
      {p::kSideHost, wire(p::encode_config_result, p::ConfigResultMsg{1, 0, 0, 0x0001}, 13)},
      {p::kSideHost, wire(p::encode_frame, sample_frame(), 11)},
  };
  for (const Case& c : cases) {
    p::Decoder ref(c.side);
    const auto expect = feed(ref, c.w);
    ASSERT_EQ(expect.size(), 1u);
    for (size_t bit = 0; bit < c.w.size() * 8; ++bit) {
      Bytes bad = c.w;
      bad[bit / 8] = static_cast<uint8_t>(bad[bit / 8] ^ (1u << (bit % 8)));
      p::Decoder d(c.side);
      const auto got = feed(d, cat(bad, c.w));
      ASSERT_EQ(got.size(), 1u) << "type " << int(expect[0].type) << " bit " << bit;
      EXPECT_EQ(got[0].payload, expect[0].payload);
      EXPECT_EQ(got[0].seq, expect[0].seq);
      EXPECT_GE(total(drops(d)), 1u) << "type " << int(expect[0].type) << " bit " << bit;
      EXPECT_EQ(d.counters().ok, 1u);
    }
  }
}

TEST(ProtocolTest, EveryTruncationIsDroppedInExactlyOneCounter) {
  const Bytes w = wire(p::encode_frame, sample_frame(), 12);
  for (size_t keep = 2; keep + 1 < w.size(); ++keep) {  // leading 0x00 + 1.. bytes, no closing
    p::Decoder d(p::kSideHost);
    const auto got = feed(d, cat(Bytes(w.begin(), w.begin() + static_cast<long>(keep)), w));
    ASSERT_EQ(got.size(), 1u) << keep;
    EXPECT_EQ(got[0].seq, 12);
    EXPECT_EQ(total(drops(d)), 1u) << keep;
  }
}

TEST(ProtocolTest, FrameCutInsideItsLastBlockCountsTruncated) {
  const Bytes w = wire(p::encode_ack, p::AckMsg{0x05, 0x0102}, 7);  // 00 03 83 07 06 .. EE 00
  p::Decoder d(p::kSideHost);
  const auto got = feed(d, cat(Bytes(w.begin(), w.end() - 2), w));  // lose 0xEE and the 0x00
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(drops(d), (Drops{0, 1, 0, 0, 0, 0}));
}

TEST(ProtocolTest, GarbageBetweenFramesCostsNoValidFrame) {
  const Bytes a = wire(p::encode_heading, p::HeadingMsg{1}, 1);
  const Bytes b = wire(p::encode_heading, p::HeadingMsg{2}, 2);
  p::Decoder d(p::kSideBoard);
  // 7 non-zero bytes: a COBS block promising 0x54 bytes, ended by b's leading 0x00.
  auto got = feed(d, cat(cat(a, Bytes(7, 0x55)), b));
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].seq, 1);
  EXPECT_EQ(got[1].seq, 2);
  EXPECT_EQ(drops(d), (Drops{0, 1, 0, 0, 0, 0}));
  // Garbage with zeros in it: 01 00 -> a 1-byte frame; 02 41 (00 of b) -> a 1-byte frame.
  got = feed(d, cat(cat(a, Bytes{0x01, 0x00, 0x02, 0x41}), b));
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(drops(d), (Drops{0, 1, 2, 0, 0, 0}));
}

TEST(ProtocolTest, OversizedFrameIsCountedOnceAndTheNextFrameDecodes) {
  const Bytes good = wire(p::encode_heading, p::HeadingMsg{3}, 3);
  p::Decoder d(p::kSideBoard);
  const auto got =
      feed(d, cat(cat(cat(cat({0x00}, Bytes(300, 0x01)), {0x00}), Bytes(200, 0xFF)), good));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].seq, 3);
  EXPECT_EQ(drops(d), (Drops{0, 0, 0, 2, 0, 0}));
}

TEST(ProtocolTest, TwoFramesBackToBackDecodeWithOrWithoutTheSecondLeadingDelimiter) {
  const Bytes a = wire(p::encode_heading, p::HeadingMsg{10}, 10);
  const Bytes b = wire(p::encode_heading, p::HeadingMsg{11}, 11);
  p::Decoder d(p::kSideBoard);
  EXPECT_EQ(feed(d, cat(a, b)).size(), 2u);
  EXPECT_EQ(feed(d, cat(a, Bytes(b.begin() + 1, b.end()))).size(), 2u);
  EXPECT_EQ(total(drops(d)), 0u);
  EXPECT_EQ(d.counters().ok, 4u);
}

TEST(ProtocolTest, ZeroInTheMiddleSplitsTheFrameIntoTwoTruncatedOnes) {
  Bytes bad = wire(p::encode_heading, p::HeadingMsg{0x11223344u}, 0x0102);
  ASSERT_EQ(bad[1], 0x0A) << "one COBS block: 9 message bytes, no zero";
  bad[5] = 0x00;  // after 0A 07 02 01: the block promised 5 more bytes
  p::Decoder d(p::kSideBoard);
  const auto got = feed(d, cat(bad, wire(p::encode_heading, p::HeadingMsg{5}, 6)));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].seq, 6);
  EXPECT_EQ(drops(d), (Drops{0, 2, 0, 0, 0, 0})) << "33 22 11 97 93: block 0x33 cut by the 0x00";
}

TEST(ProtocolTest, BadCrcIsCountedAsCrc) {
  p::Decoder d(p::kSideBoard);
  const auto got = feed(d, cat(raw_frame(p::msg::kHeading, 1, {1, 2, 3, 4}, 0x0001),
                               raw_frame(p::msg::kHeading, 2, {1, 2, 3, 4})));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].seq, 2);
  EXPECT_EQ(drops(d), (Drops{1, 0, 0, 0, 0, 0}));
}

TEST(ProtocolTest, TooShortForHeaderAndCrcIsMalformed) {
  p::Decoder d(p::kSideBoard);
  feed(d, {0x00, 0x05, 0x01, 0x02, 0x03, 0x04, 0x00});  // 4 bytes
  EXPECT_EQ(drops(d), (Drops{0, 0, 1, 0, 0, 0}));
}

TEST(ProtocolTest, UnknownTypeIsCountedWithTypeAndSeqForTheNak) {
  p::Decoder d(p::kSideBoard);
  auto got = feed(d, raw_frame(0x42, 0x0304, {}));
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(drops(d), (Drops{0, 0, 0, 0, 1, 0}));
  EXPECT_EQ(d.rejected_type(), 0x42);
  EXPECT_EQ(d.rejected_seq(), 0x0304);
  // A board -> host message is unknown to the board, and vice versa.
  got = feed(d, wire(p::encode_ack, p::AckMsg{1, 1}, 1));
  EXPECT_TRUE(got.empty());
  p::Decoder h(p::kSideHost);
  got = feed(h, wire(p::encode_heading, p::HeadingMsg{1}, 1));
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(drops(d), (Drops{0, 0, 0, 0, 2, 0}));
  EXPECT_EQ(drops(h), (Drops{0, 0, 0, 0, 1, 0}));
}

TEST(ProtocolTest, WrongPayloadLengthIsCountedAsBadLength) {
  p::Decoder d(p::kSideBoard);
  feed(d, raw_frame(p::msg::kHeading, 1, {1, 2, 3}));
  feed(d, raw_frame(p::msg::kGetStatus, 2, {0, 0}));
  Bytes samples(10 + 75, 0);
  samples[9] = 61;  // 61 codes need 77 bytes
  feed(d, raw_frame(p::msg::kSamples, 3, samples));
  samples[9] = p::kMaxBlockCodes + 1;
  feed(d, raw_frame(p::msg::kSamples, 4, samples));
  feed(d, raw_frame(p::msg::kSamples, 5, {1, 2, 3}));  // no count byte
  EXPECT_EQ(drops(d), (Drops{0, 0, 0, 0, 0, 5}));
  EXPECT_EQ(d.rejected_type(), p::msg::kSamples);
  EXPECT_EQ(d.rejected_seq(), 5);
  EXPECT_EQ(d.counters().ok, 0u);
}

TEST(ProtocolTest, ResetCountersClearsEveryCounter) {
  p::Decoder d(p::kSideBoard);
  feed(d, cat(raw_frame(0x42, 1, {}), wire(p::encode_heading, p::HeadingMsg{1}, 1)));
  d.reset_counters();
  EXPECT_EQ(total(drops(d)), 0u);
  EXPECT_EQ(d.counters().ok, 0u);
}

// Seeded random bytes (a 64-bit LCG, Knuth's MMIX constants) never wedge the decoder: the next
// valid frame after them decodes, every frame they contain is counted exactly once.
TEST(ProtocolTest, RandomBytesNeverWedgeTheDecoder) {
  uint64_t s = 0x9E3779B97F4A7C15u;
  p::Decoder d(p::kSideBoard);
  const Bytes good = wire(p::encode_samples, sample_block(42, 60), 99);
  for (int round = 0; round < 50; ++round) {
    Bytes junk(2000);
    for (auto& b : junk) {
      s = s * 6364136223846793005u + 1442695040888963407u;
      b = static_cast<uint8_t>(s >> 56);
    }
    const uint32_t before = d.counters().ok + total(drops(d));
    uint32_t terminated = 0;  // non-empty frames the junk closes with a 0x00 (incl. good's lead)
    bool open = false;
    for (uint8_t b : cat(junk, {0x00})) {
      if (b == 0 && open) ++terminated;
      open = b != 0;
    }
    const auto got = feed(d, cat(junk, good));
    EXPECT_EQ(d.counters().ok + total(drops(d)) - before, terminated + 1)
        << "every frame lands in exactly one counter";
    ASSERT_GE(got.size(), 1u);
    EXPECT_EQ(got.back().seq, 99);
    EXPECT_EQ(got.back().payload.size(), 85u);
  }
}

// A link with 1 % of its bytes damaged (seeded: bit flip, byte lost, byte inserted, byte
// doubled, in equal shares), 5000 FRAMEs: no damaged frame is ever delivered as a message, each
// fault costs at most one frame, and every lost frame is accounted for twice over: by the seq
// gaps the receiver sees and by the decoder's drop counters.
TEST(ProtocolTest, OnePercentByteFaultsCostAtMostOneFrameEachAndAreAllAccountedFor) {
  uint64_t s = 0x0123456789ABCDEFu;
  auto next = [&s]() {
    s = s * 6364136223846793005u + 1442695040888963407u;
    return static_cast<uint32_t>(s >> 32);
  };
  const uint32_t sent = 5000;
  std::vector<Bytes> originals;
  Bytes stream;
  uint32_t faults = 0;
  for (uint32_t i = 0; i < sent; ++i) {
    p::FrameMsg f = sample_frame();
    f.frame_index = i;
    f.timestamp_us = i * 10000u;
    f.carrier[0].x_um = static_cast<int32_t>(next());
    const Bytes w = wire(p::encode_frame, f, static_cast<uint16_t>(i));
    p::Decoder ref(p::kSideHost);
    originals.push_back(feed(ref, w).at(0).payload);
    const bool last = i + 1 == sent;  // kept intact so the gap count covers the whole run
    for (uint8_t b : w) {
      if (last || next() % 100 != 0) {
        stream.push_back(b);
        continue;
      }
      ++faults;
      switch (next() % 4) {
        case 0:
          stream.push_back(static_cast<uint8_t>(b ^ (1u << (next() % 8))));
          break;
        case 1:
          break;  // lost
        case 2:
          stream.push_back(static_cast<uint8_t>(next()));
          stream.push_back(b);
          break;
        default:
          stream.push_back(b);
          stream.push_back(b);
      }
    }
  }
  p::Decoder d(p::kSideHost);
  p::SeqGapCounter<uint16_t> gaps;
  uint32_t delivered = 0;
  uint32_t false_messages = 0;
  uint32_t first_seq = 0;  // frames lost before the first delivered one precede any gap
  for (const Received& r : feed(d, stream)) {
    if (delivered == 0) first_seq = r.seq;
    ++delivered;
    gaps.observe(r.seq);
    if (r.type != p::msg::kFrame || r.payload != originals.at(r.seq)) ++false_messages;
  }
  const uint32_t lost = sent - delivered;
  RecordProperty("faults", static_cast<int>(faults));
  RecordProperty("lost_frames", static_cast<int>(lost));
  EXPECT_EQ(false_messages, 0u);
  EXPECT_GT(faults, 3000u) << "about 1 % of 370000 bytes";
  EXPECT_GT(lost, 0u) << "a 74-byte frame survives 1 % byte faults with probability 0.99^74 = 48 %";
  EXPECT_LE(lost, faults) << "one fault costs at most one frame";
  EXPECT_EQ(first_seq + gaps.missing(), lost) << "the seq gaps name every lost frame";
  EXPECT_GE(total(drops(d)), lost) << "every lost frame shows in a drop counter";
  EXPECT_EQ(d.counters().ok, delivered);
}

// docs/protocol.md §7: no HELLO frame may contain "!!!" (a Mega bootloader's monitor trigger),
// whatever the seq, when its nonce comes from hello_nonce().
TEST(ProtocolTest, HelloFramesWithHelloNonceNeverContainThreeExclamationMarks) {
  uint32_t with_bang = 0;
  for (uint32_t c = 0; c < 70000; ++c) {
    const uint32_t counter = c * 0x01010101u + (c >> 3);  // sweeps 0x21 through every byte
    const uint32_t nonce = p::hello_nonce(counter);
    for (int i = 0; i < 4; ++i) EXPECT_NE((nonce >> (8 * i)) & 0xFF, 0x21u);
    const Bytes w =
        wire(p::encode_hello, p::HelloReq{p::kProtocolVersion, nonce}, static_cast<uint16_t>(c));
    for (size_t i = 0; i + 2 < w.size(); ++i) {
      if (w[i] == 0x21 && w[i + 1] == 0x21 && w[i + 2] == 0x21) ++with_bang;
    }
  }
  EXPECT_EQ(with_bang, 0u);
  EXPECT_EQ(p::hello_nonce(0x21212121u), 0x22222222u);
  EXPECT_EQ(p::hello_nonce(0x12345678u), 0x12345678u);
}

TEST(ProtocolTest, SaturatingHelpersNeverWrap) {
  uint32_t c = 0xFFFFFFFEu;
  p::sat_inc(&c);
  EXPECT_EQ(c, 0xFFFFFFFFu);
  p::sat_inc(&c);
  EXPECT_EQ(c, 0xFFFFFFFFu);
  EXPECT_EQ(p::sat_u16(65534), 65534);
  EXPECT_EQ(p::sat_u16(65536), 65535);
}

// ---------------------------------------------------------------------------------------------
// Sequence gaps
// ---------------------------------------------------------------------------------------------
TEST(ProtocolTest, SeqGapCounterCountsMissingMessagesAcrossTheWrap) {
  p::SeqGapCounter<uint16_t> g;
  EXPECT_EQ(g.observe(65533), 0) << "the first one sets the start";
  EXPECT_EQ(g.observe(65534), 0);
  EXPECT_EQ(g.observe(1), 2) << "65535 and 0 missing";
  EXPECT_EQ(g.observe(2), 0);
  EXPECT_EQ(g.observe(2), 0) << "a repeat";
  EXPECT_EQ(g.observe(0), 0) << "an old one";
  EXPECT_EQ(g.observe(10), 7);
  EXPECT_EQ(g.missing(), 9u);
  EXPECT_EQ(g.gaps(), 2u);
  EXPECT_EQ(g.repeats(), 2u);
  g.reset();
  EXPECT_EQ(g.observe(500), 0);
  EXPECT_EQ(g.missing(), 0u);
}

TEST(ProtocolTest, SeqGapCounterOnBlockIndices) {
  p::SeqGapCounter<uint32_t> g;
  g.observe(0xFFFFFFFEu);
  EXPECT_EQ(g.observe(0xFFFFFFFFu), 0u);
  EXPECT_EQ(g.observe(0), 0u);
  EXPECT_EQ(g.observe(100), 99u);
  EXPECT_EQ(g.missing(), 99u);
}

// docs/protocol.md §6: three 60-code blocks in flight; the rings' sizes bound it.
TEST(ProtocolTest, LockstepWindowFollowsFromTheBoardsRings) {
  EXPECT_EQ(p::wire_len(p::samples_payload_len(60)), 93u);
  EXPECT_EQ(p::wire_len(p::kFrameLen), 74u);
  EXPECT_EQ(p::lockstep_window(60), 3u);  // 2 x 93 <= 255 < 3 x 93; 3 x 74 <= 255 < 4 x 74
  EXPECT_EQ(p::lockstep_window(96), 2u);  // 138-byte blocks: one more fits beside the one read
}

// docs/protocol.md §11's exchanges: request + reply on the wire.
TEST(ProtocolTest, ConfigurationAndStatusTravelInShortMessages) {
  p::SetConfigPart part{};
  EXPECT_EQ(wire(p::encode_set_config, part, 0).size(), 35u);
  EXPECT_EQ(wire(p::encode_ack, p::AckMsg{3, 0}, 0).size(), 11u);
  EXPECT_EQ(wire(p::encode_commit_config, p::CommitConfigMsg{1}, 0).size(), 10u);
  EXPECT_EQ(wire(p::encode_config_result, p::ConfigResultMsg{}, 0).size(), 14u);
  EXPECT_EQ(wire(p::encode_get_status, p::GetStatusMsg{0}, 0).size(), 9u);
  EXPECT_EQ(wire(p::encode_status, p::StatusPart{}, 0).size(), 47u);
  EXPECT_EQ(p::kConfigParts * p::kConfigPartBytes, p::kDeviceConfigLen);
  EXPECT_EQ(p::kStatusParts * p::kStatusPartBytes, p::kStatusRecordLen);
}

}  // namespace
