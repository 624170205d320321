// The firmware application (firmware/app/board_app.hpp) on the host, with the link as byte
// arrays and the slot timer driven by the test: handshake, configuration round trip and
// rejection, EEPROM save and corruption fallback, lockstep frames equal to fw::process_frame,
// real-time prefill, underrun flagged, malformed input counted and answered without wedging, a
// full transmit buffer dropping (never blocking) and saying so.
#include "firmware/app/board_app.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

#include "firmware/version.hpp"

namespace {

namespace fw = hc::fw;
namespace p = hc::proto;
using Bytes = std::vector<uint8_t>;

// ---- the host-side board: link buffers, clocks, slot engine, EEPROM ---------------------------
Bytes g_tx;
bool g_tx_full = false;
uint16_t g_tx_drops = 0;
uint16_t g_rx_overruns = 0;  // what the UART driver would count (ring full, hardware overrun)
uint32_t g_cycles = 0;
uint32_t g_us = 0;
fw::SlotEngine g_engine;
fw::BlockFifo* g_fifo = nullptr;
bool g_running = false;
uint8_t g_source = 0;
std::vector<uint8_t> g_eeprom(4096, 0xFF);

bool hal_send(const uint8_t* d, uint16_t n) {
  if (g_tx_full) {
    ++g_tx_drops;
    return false;
  }
  g_tx.insert(g_tx.end(), d, d + n);
  return true;
}
uint32_t hal_cycles() {
  return g_cycles += 1000;  // every reading 1000 cycles later: a frame "takes" 1000 - overhead
}
uint32_t hal_micros() {
  return g_us;
}
uint32_t hal_millis() {
  return g_us / 1000;
}
void hal_start(uint8_t source, const p::DeviceConfig&, fw::BlockFifo* fifo) {
  g_engine.reset(source);
  g_fifo = fifo;
  g_source = source;
  g_running = true;
}
void hal_stop() {
  g_running = false;
}
bool hal_take(fw::FrameInputs* f) {
  return g_engine.take_frame(f);
}
uint16_t hal_drops() {
  return g_tx_drops;
}
uint16_t hal_rx_overruns() {
  return g_rx_overruns;
}
uint8_t ee_rd(uint16_t a) {
  return g_eeprom.at(a);
}
void ee_wr(uint16_t a, uint8_t v) {
  g_eeprom.at(a) = v;
}

fw::Hal make_hal() {
  fw::Hal h;
  h.send = hal_send;
  h.cycles = hal_cycles;
  h.micros = hal_micros;
  h.millis = hal_millis;
  h.schedule_start = hal_start;
  h.schedule_stop = hal_stop;
  h.take_frame = hal_take;
  h.tx_drops = hal_drops;
  h.rx_overruns = hal_rx_overruns;
  h.probe_overhead = 40;
  h.reset_flags = 0x02;
  return h;
}

struct Msg {
  uint8_t type;
  uint16_t seq;
  Bytes payload;
};

class BoardAppTest : public ::testing::Test {
 protected:
  void SetUp() override {
    g_tx.clear();
    g_tx_full = false;
    g_tx_drops = 0;
    g_rx_overruns = 0;
    g_us = 0;
    g_running = false;
    std::fill(g_eeprom.begin(), g_eeprom.end(), uint8_t{0xFF});
  }
  void boot() {
    store_ = std::make_unique<fw::ConfigStore>(ee_rd, ee_wr);
    app_ = std::make_unique<fw::BoardApp>(make_hal(), store_.get());
    app_->begin();
    host_ = std::make_unique<p::Decoder>(p::kSideHost);
  }
  void send(const Bytes& wire) {
    for (uint8_t b : wire) app_->on_byte(b);
  }
  template <typename M, typename F>
  void send(F encode, const M& m) {
    Bytes out(p::kMaxWireFrame);
    const uint16_t n = encode(m, seq_++, out.data(), static_cast<uint16_t>(out.size()));
    ASSERT_GT(n, 0);
    out.resize(n);
    send(out);
  }
  void send_empty(uint8_t type) {
    Bytes out(p::kMaxWireFrame);
    out.resize(p::encode_empty(type, seq_++, out.data(), static_cast<uint16_t>(out.size())));
    send(out);
  }
  // Everything the board sent since the last call.
  std::vector<Msg> replies() {
    std::vector<Msg> got;
    for (uint8_t b : g_tx) {
      if (host_->push(b))
        got.push_back({host_->type(), host_->seq(),
                       Bytes(host_->payload(), host_->payload() + host_->payload_len())});
    }
    g_tx.clear();
    return got;
  }
  Msg one_reply(uint8_t type) {
    std::vector<Msg> r = replies();
    EXPECT_EQ(r.size(), 1u);
    if (r.empty()) return {0, 0, {}};
    EXPECT_EQ(r[0].type, type);
    return r[0];
  }
  // SET_CONFIG in its parts, each ACKed, then COMMIT_CONFIG: the board's CONFIG_RESULT.
  p::ConfigResultMsg configure(const p::DeviceConfig& c) {
    uint8_t image[p::kDeviceConfigLen];
    p::put_device_config(c, image);
    for (uint8_t part = 0; part < p::kConfigParts; ++part) {
      const p::SetConfigPart m = p::config_part(image, part);
      send(p::encode_set_config, m);
      one_reply(p::msg::kAck);
    }
    send(p::encode_commit_config, p::CommitConfigMsg{p::crc16(image, p::kDeviceConfigLen)});
    const Msg r = one_reply(p::msg::kConfigResult);
    p::ConfigResultMsg cr{};
    EXPECT_TRUE(p::parse_config_result(r.payload.data(), uint16_t(r.payload.size()), &cr));
    EXPECT_EQ(cr.ref_seq, uint16_t(seq_ - 1));
    return cr;
  }
  // Both halves of STATUS.
  p::StatusMsg status() {
    uint8_t record[p::kStatusRecordLen];
    for (uint8_t part = 0; part < p::kStatusParts; ++part) {
      send(p::encode_get_status, p::GetStatusMsg{part});
      const Msg r = one_reply(p::msg::kStatus);
      p::StatusPart sp{};
      EXPECT_TRUE(p::parse_status(r.payload.data(), uint16_t(r.payload.size()), &sp));
      EXPECT_EQ(sp.part, part);
      EXPECT_EQ(sp.ref_seq, uint16_t(seq_ - 1));
      std::copy_n(sp.bytes, p::kStatusPartBytes, record + part * p::kStatusPartBytes);
    }
    p::StatusMsg st{};
    p::read_status_record(record, &st);
    return st;
  }
  void set_mode(uint8_t mode, uint8_t flags = p::kSetModeReset) {
    p::SetModeMsg m{mode, flags};
    send(p::encode_set_mode, m);
    one_reply(p::msg::kAck);
  }
  p::SamplesMsg block(uint32_t index, uint16_t base) {
    p::SamplesMsg s{};
    s.h.frame_index = index;
    s.h.heading_turns = 0x10000000u * index;
    s.h.lock_bits = 0x03;
    s.h.count = fw::kConversionsPerFrame;
    for (uint8_t i = 0; i < s.h.count; ++i) s.codes[i] = uint16_t((base + 37 * i) % 1024);
    return s;
  }
  // One frame period of the slot timer (what Timer1 does on the board).
  void run_frame_slots() {
    for (uint8_t s = 0; s < fw::kSlotsPerFrame; ++s) {
      if (!g_running) return;
      g_us += 125;
      const uint8_t ch = g_engine.begin_slot(g_us, 0x03, g_fifo);
      if (ch != fw::kSlotIdle && g_source == fw::SlotEngine::kSourceAdc)
        g_engine.add_conversion(ch, uint16_t(300 + ch));
    }
  }

  std::unique_ptr<fw::ConfigStore> store_;
  std::unique_ptr<fw::BoardApp> app_;
  std::unique_ptr<p::Decoder> host_;
  uint16_t seq_ = 0;
};

TEST_F(BoardAppTest, HelloIsAnsweredWithVersionsNonceAndEepromStatus) {
  boot();
  p::HelloReq h{p::kProtocolVersion, 0xCAFEF00Du};
  send(p::encode_hello, h);
  const Msg r = one_reply(p::msg::kHelloResp);
  p::HelloResp resp;
  ASSERT_TRUE(p::parse_hello_resp(r.payload.data(), uint16_t(r.payload.size()), &resp));
  EXPECT_EQ(r.seq, 0);  // the board's first message after reset
  EXPECT_EQ(resp.nonce, 0xCAFEF00Du);
  EXPECT_EQ(resp.protocol_version, p::kProtocolVersion);
  EXPECT_EQ(resp.fw_major, fw::kFirmwareVersionMajor);
  EXPECT_EQ(resp.eeprom_status, p::kEepromBlank);
  EXPECT_EQ(resp.mode, p::kModeIdle);
  EXPECT_EQ(resp.reset_flags, 0x02);
  EXPECT_EQ(resp.max_block_codes, 60);
  EXPECT_EQ(resp.fifo_capacity, fw::kBlockFifoDepth * 60);
}

TEST_F(BoardAppTest, SetConfigInPartsIsAppliedAtTheCommitAndARejectedOneChangesNothing) {
  boot();
  p::DeviceConfig c = p::default_device_config();
  c.pipeline.z_um = 2000000;
  c.pipeline.cal[1].phi.a2 = 12345678;
  c.adc_input[5] = 9;
  uint8_t image[p::kDeviceConfigLen];
  p::put_device_config(c, image);
  p::ConfigResultMsg cr = configure(c);
  EXPECT_EQ(cr.result, fw::kCheckOk);
  EXPECT_EQ(cr.crc, p::crc16(image, p::kDeviceConfigLen));
  EXPECT_EQ(app_->config().pipeline.z_um, 2000000);
  EXPECT_EQ(app_->config().pipeline.cal[1].phi.a2, 12345678);
  EXPECT_EQ(app_->config().adc_input[5], 9);
  // The commit sent again (its reply lost) gives the same reply.
  send(p::encode_commit_config, p::CommitConfigMsg{cr.crc});
  p::ConfigResultMsg again{};
  ASSERT_TRUE(p::parse_config_result(one_reply(p::msg::kConfigResult).payload.data(),
                                     p::kConfigResultLen, &again));
  EXPECT_EQ(again.result, fw::kCheckOk);
  EXPECT_EQ(again.crc, cr.crc);

  p::DeviceConfig bad = c;
  bad.adc_input[2] = 16;
  cr = configure(bad);
  EXPECT_EQ(cr.result, p::kCheckBadAdcInput);
  EXPECT_EQ(cr.first_bad, 2);
  EXPECT_EQ(cr.crc, p::crc16(image, p::kDeviceConfigLen));  // still the previous one
  EXPECT_EQ(app_->config().adc_input[2], 2);

  // Parts not staged (here: part 3 of another image) make the commit's CRC differ: NAK, nothing
  // applied. So does a part index out of range.
  p::DeviceConfig other = c;
  other.heading_fixed_turns = 0x12345678u;  // in part 3
  uint8_t other_image[p::kDeviceConfigLen];
  p::put_device_config(other, other_image);
  send(p::encode_commit_config, p::CommitConfigMsg{p::crc16(other_image, p::kDeviceConfigLen)});
  p::NakMsg nak{};
  ASSERT_TRUE(p::parse_nak(one_reply(p::msg::kNak).payload.data(), p::kNakLen, &nak));
  EXPECT_EQ(nak.ref_type, p::msg::kCommitConfig);
  EXPECT_EQ(nak.reason, p::kNakConfigCrc);
  EXPECT_EQ(app_->config().heading_fixed_turns, c.heading_fixed_turns);
  p::SetConfigPart part{};
  part.part = p::kConfigParts;
  send(p::encode_set_config, part);
  ASSERT_TRUE(p::parse_nak(one_reply(p::msg::kNak).payload.data(), p::kNakLen, &nak));
  EXPECT_EQ(nak.reason, p::kNakBadValue);
  // Not while the slot timer runs.
  set_mode(p::kModeLive);
  send(p::encode_set_config, p::SetConfigPart{});
  ASSERT_TRUE(p::parse_nak(one_reply(p::msg::kNak).payload.data(), p::kNakLen, &nak));
  EXPECT_EQ(nak.reason, p::kNakWrongMode);
}

TEST_F(BoardAppTest, SavedConfigSurvivesARestartAndCorruptionFallsBackToDefaults) {
  boot();
  p::DeviceConfig c = p::default_device_config();
  c.pipeline.z_um = 1234567;
  configure(c);
  send_empty(p::msg::kSaveConfig);
  one_reply(p::msg::kAck);
  boot();  // reset
  EXPECT_EQ(app_->eeprom_status(), p::kEepromOk);
  EXPECT_EQ(app_->config().pipeline.z_um, 1234567);
  for (auto& b : g_eeprom) b = static_cast<uint8_t>(b ^ 0x5A);  // scramble the whole EEPROM
  boot();
  EXPECT_EQ(app_->eeprom_status(), p::kEepromBadCrc);
  EXPECT_EQ(app_->config().pipeline.z_um, p::default_device_config().pipeline.z_um);
  // and every FRAME says the board runs on defaults
  set_mode(p::kModeHilLockstep);
  send(p::encode_samples, block(0, 100));
  const Msg f = one_reply(p::msg::kFrame);
  p::FrameMsg fm;
  ASSERT_TRUE(p::parse_frame(f.payload.data(), uint16_t(f.payload.size()), &fm));
  EXPECT_EQ(fm.frame_flags & p::kFrameDefaults, p::kFrameDefaults);
  // A configuration uploaded by the host replaces the defaults (EEPROM status unchanged).
  configure(p::default_device_config());
  send(p::encode_samples, block(1, 100));
  const Msg f2 = one_reply(p::msg::kFrame);
  ASSERT_TRUE(p::parse_frame(f2.payload.data(), uint16_t(f2.payload.size()), &fm));
  EXPECT_EQ(fm.frame_flags & p::kFrameDefaults, 0);
  EXPECT_EQ(app_->eeprom_status(), p::kEepromBadCrc);
}

TEST_F(BoardAppTest, LockstepAnswersEachBlockWithTheFrameOfProcessFrame) {
  boot();
  p::DeviceConfig c = p::default_device_config();
  c.heading_source = p::kHeadingFromHost;
  configure(c);
  send_empty(p::msg::kSaveConfig);
  one_reply(p::msg::kAck);
  set_mode(p::kModeHilLockstep);
  for (uint32_t i = 0; i < 5; ++i) {
    const p::SamplesMsg s = block(i, uint16_t(50 + 90 * i));
    send(p::encode_samples, s);
    const Msg r = one_reply(p::msg::kFrame);
    p::FrameMsg fm;
    ASSERT_TRUE(p::parse_frame(r.payload.data(), uint16_t(r.payload.size()), &fm));
    fw::FrameAccumulator acc;
    for (uint8_t k = 0; k < s.h.count; ++k) acc.add(uint8_t(k % 6), s.codes[k]);
    const bool locked[2] = {true, true};
    fw::FrameOutput out;
    fw::process_frame(c.pipeline, acc, locked, s.h.heading_turns, out);
    EXPECT_EQ(fm.frame_index, i);
    EXPECT_EQ(fm.mode, p::kModeHilLockstep);
    EXPECT_EQ(fm.heading_turns, s.h.heading_turns);
    EXPECT_EQ(fm.cycles, 1000u - 40u);
    EXPECT_EQ(fm.frame_flags, 0);
    for (int k = 0; k < 2; ++k) {
      EXPECT_EQ(fm.carrier[k].flags, out.carrier[k].flags);
      EXPECT_EQ(fm.carrier[k].s_phi_q29, out.carrier[k].s_phi_q29);
      EXPECT_EQ(fm.carrier[k].s_psi_q29, out.carrier[k].s_psi_q29);
      EXPECT_EQ(fm.carrier[k].x_um, out.carrier[k].x_um);
      EXPECT_EQ(fm.carrier[k].y_um, out.carrier[k].y_um);
    }
  }
  // A skipped block index is flagged and counted.
  send(p::encode_samples, block(7, 1));
  p::FrameMsg fm;
  const Msg r = one_reply(p::msg::kFrame);
  ASSERT_TRUE(p::parse_frame(r.payload.data(), uint16_t(r.payload.size()), &fm));
  EXPECT_EQ(fm.frame_flags & p::kFrameBlockGap, p::kFrameBlockGap);
  EXPECT_EQ(fm.block_gaps, 2);
}

TEST_F(BoardAppTest, RealtimeStartsAfterPrefillRunsOnTheSlotClockAndFlagsUnderrun) {
  boot();
  set_mode(p::kModeHilRealtime);
  EXPECT_FALSE(g_running);
  for (uint32_t i = 0; i < fw::kRealtimePrefill; ++i) {
    EXPECT_FALSE(g_running) << i;
    send(p::encode_samples, block(i, uint16_t(10 * i)));
  }
  EXPECT_TRUE(replies().empty());  // no NAK, no frame yet
  ASSERT_TRUE(g_running);
  std::vector<p::FrameMsg> frames;
  for (int f = 0; f < 6; ++f) {
    run_frame_slots();
    app_->poll();
    for (const Msg& m : replies()) {
      ASSERT_EQ(m.type, p::msg::kFrame);
      p::FrameMsg fm;
      ASSERT_TRUE(p::parse_frame(m.payload.data(), uint16_t(m.payload.size()), &fm));
      frames.push_back(fm);
    }
  }
  // Frames 0..3 from the blocks, then underruns (frame 4 closes at the 6th period's start).
  ASSERT_EQ(frames.size(), 5u);
  for (uint32_t i = 0; i < 4; ++i) {
    EXPECT_EQ(frames[i].frame_index, i);
    EXPECT_EQ(frames[i].frame_flags & p::kFrameUnderrun, 0);
    EXPECT_EQ(frames[i].timestamp_us, 125u * (80u * (i + 1) + 1));  // the next frame's slot 0
    EXPECT_EQ(frames[i].fifo_level, 60u * (3 - i));
  }
  EXPECT_EQ(frames[4].frame_flags & p::kFrameUnderrun, p::kFrameUnderrun);
  EXPECT_EQ(frames[4].fifo_underruns, 1);
  EXPECT_EQ(frames[4].frame_index, 4u);
}

TEST_F(BoardAppTest, RealtimeRunShorterThanThePrefillStartsAfterTheTimeout) {
  boot();
  set_mode(p::kModeHilRealtime);
  send(p::encode_samples, block(0, 5));
  send(p::encode_samples, block(1, 6));
  g_us += fw::kRealtimePrefillTimeoutUs - 1;
  app_->poll();
  EXPECT_FALSE(g_running);
  g_us += 1;
  app_->poll();
  ASSERT_TRUE(g_running);
  run_frame_slots();
  run_frame_slots();
  app_->poll();
  run_frame_slots();
  app_->poll();
  std::vector<Msg> r = replies();
  ASSERT_EQ(r.size(), 2u);
  p::FrameMsg fm;
  ASSERT_TRUE(p::parse_frame(r[1].payload.data(), uint16_t(r[1].payload.size()), &fm));
  EXPECT_EQ(fm.frame_index, 1u);
  EXPECT_EQ(fm.frame_flags & p::kFrameUnderrun, 0);
}

TEST_F(BoardAppTest, SamplesOutsideHilModesOrWithTheWrongCountAreRefused) {
  boot();
  send(p::encode_samples, block(0, 0));
  Msg r = one_reply(p::msg::kNak);
  p::NakMsg nak;
  ASSERT_TRUE(p::parse_nak(r.payload.data(), uint16_t(r.payload.size()), &nak));
  EXPECT_EQ(nak.reason, p::kNakWrongMode);
  set_mode(p::kModeHilLockstep);
  p::SamplesMsg s = block(0, 0);
  s.h.count = 30;
  send(p::encode_samples, s);
  r = one_reply(p::msg::kNak);
  ASSERT_TRUE(p::parse_nak(r.payload.data(), uint16_t(r.payload.size()), &nak));
  EXPECT_EQ(nak.reason, p::kNakBadBlock);
  EXPECT_EQ(nak.detail, 30);
}

TEST_F(BoardAppTest, GarbageAndBadFramesAreCountedAndTheNextHelloStillWorks) {
  boot();
  Bytes junk;
  for (int i = 0; i < 600; ++i) junk.push_back(static_cast<uint8_t>((i * 73 + 11) & 0xFF));
  send(junk);
  // A valid frame of an unknown type: NAK kNakUnknownType naming it.
  Bytes unk(p::kMaxWireFrame);
  {
    p::FrameWriter w(unk.data(), uint16_t(unk.size()), 0x42, 77);
    unk.resize(w.finish());
  }
  send(unk);
  // A corrupted HELLO: CRC error, silently dropped.
  Bytes hello(p::kMaxWireFrame);
  p::HelloReq h{1, 5};
  hello.resize(p::encode_hello(h, 9, hello.data(), uint16_t(hello.size())));
  Bytes bad = hello;
  bad[bad.size() - 3] ^=
      0x80;  // inside the CRC bytes (never made 0x00 by flipping bit 7 of a COBS byte != 0x80)
  ASSERT_NE(bad[bad.size() - 3], 0);
  auto drops = [&] {
    const p::RxCounters& c = app_->rx_counters();
    return c.crc + c.truncated + c.malformed + c.oversized + c.unknown_type + c.bad_length;
  };
  const uint32_t before = drops();
  send(bad);
  EXPECT_EQ(drops(), before + 1);
  std::vector<Msg> r = replies();
  bool saw_unknown = false;
  for (const Msg& m : r) {
    if (m.type != p::msg::kNak) continue;
    p::NakMsg nak;
    ASSERT_TRUE(p::parse_nak(m.payload.data(), uint16_t(m.payload.size()), &nak));
    if (nak.ref_type == 0x42 && nak.ref_seq == 77) {
      EXPECT_EQ(nak.reason, p::kNakUnknownType);
      saw_unknown = true;
    }
  }
  EXPECT_TRUE(saw_unknown);
  for (const Msg& m : r) EXPECT_NE(m.type, p::msg::kHelloResp);  // the corrupt HELLO got nothing
  send(hello);
  r = replies();
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].type, p::msg::kHelloResp);
}

TEST_F(BoardAppTest, FullTransmitBufferDropsMessagesAndTheNextFrameSaysSo) {
  boot();
  set_mode(p::kModeLive);
  ASSERT_TRUE(g_running);
  g_tx_full = true;
  run_frame_slots();
  run_frame_slots();
  app_->poll();  // frame 0 cannot be sent: dropped, counted, poll returns
  EXPECT_EQ(g_tx_drops, 1);
  g_tx_full = false;
  run_frame_slots();
  app_->poll();
  const Msg r = one_reply(p::msg::kFrame);
  p::FrameMsg fm;
  ASSERT_TRUE(p::parse_frame(r.payload.data(), uint16_t(r.payload.size()), &fm));
  EXPECT_EQ(fm.frame_flags & p::kFrameTxDrop, p::kFrameTxDrop);
  EXPECT_EQ(fm.tx_drops, 1);
  EXPECT_EQ(fm.mode, p::kModeLive);
  EXPECT_EQ(r.seq, 2);  // seq 0 was the ACK, 1 the dropped frame: the host sees the gap
}

TEST_F(BoardAppTest, BytesTheReceiveRingLostAreNakedFlaggedOnTheNextFrameAndCounted) {
  boot();
  set_mode(p::kModeHilLockstep);
  g_rx_overruns = 7;  // the ring overflowed while a block was being processed
  send(p::encode_samples, block(0, 100));
  std::vector<Msg> r = replies();
  ASSERT_EQ(r.size(), 2u);
  ASSERT_EQ(r[0].type, p::msg::kNak);
  p::NakMsg nak{};
  ASSERT_TRUE(p::parse_nak(r[0].payload.data(), uint16_t(r[0].payload.size()), &nak));
  EXPECT_EQ(nak.ref_type, 0);
  EXPECT_EQ(nak.reason, p::kNakRxOverrun);
  EXPECT_EQ(nak.detail, 7);
  p::FrameMsg fm{};
  ASSERT_TRUE(p::parse_frame(r[1].payload.data(), uint16_t(r[1].payload.size()), &fm));
  EXPECT_EQ(fm.frame_flags & p::kFrameRxOverrun, p::kFrameRxOverrun);
  // The next frame without new losses is clean; the driver's 16-bit counter may wrap.
  send(p::encode_samples, block(1, 100));
  ASSERT_TRUE(p::parse_frame(one_reply(p::msg::kFrame).payload.data(), p::kFrameLen, &fm));
  EXPECT_EQ(fm.frame_flags & p::kFrameRxOverrun, 0);
  g_rx_overruns = 2;  // 7 -> 65535 -> 2: 65531 more, the NAK's detail saturates
  app_->poll();
  r = replies();
  ASSERT_EQ(r.size(), 1u);
  ASSERT_TRUE(p::parse_nak(r[0].payload.data(), uint16_t(r[0].payload.size()), &nak));
  EXPECT_EQ(nak.detail, 255);
  EXPECT_EQ(status().rx_overruns, 7u + 65531u);
  set_mode(p::kModeIdle);  // the counter restarts with the others
  EXPECT_EQ(status().rx_overruns, 0u);
}

TEST_F(BoardAppTest, AHostHeadingTheFixedHeadingOverridesIsFlaggedAndCounted) {
  boot();
  p::DeviceConfig c = p::default_device_config();
  c.heading_source = p::kHeadingFixed;
  c.heading_fixed_turns = 0x40000000u;
  configure(c);
  set_mode(p::kModeHilLockstep);
  p::SamplesMsg s = block(0, 100);
  s.h.heading_turns = 0x12345678u;  // what the host means; the board uses its fixed heading
  send(p::encode_samples, s);
  p::FrameMsg fm{};
  ASSERT_TRUE(p::parse_frame(one_reply(p::msg::kFrame).payload.data(), p::kFrameLen, &fm));
  EXPECT_EQ(fm.heading_turns, 0x40000000u);
  EXPECT_EQ(fm.frame_flags & p::kFrameHeadingIgnored, p::kFrameHeadingIgnored);
  s = block(1, 100);
  s.h.heading_turns = 0x40000000u;  // the same heading: nothing ignored
  send(p::encode_samples, s);
  ASSERT_TRUE(p::parse_frame(one_reply(p::msg::kFrame).payload.data(), p::kFrameLen, &fm));
  EXPECT_EQ(fm.frame_flags & p::kFrameHeadingIgnored, 0);
  EXPECT_EQ(status().heading_ignored, 1u);

  // Live mode: a HEADING that the fixed heading overrides flags the next frame.
  set_mode(p::kModeLive);
  send(p::encode_heading, p::HeadingMsg{0x01000000u});
  run_frame_slots();
  run_frame_slots();
  app_->poll();
  ASSERT_TRUE(p::parse_frame(one_reply(p::msg::kFrame).payload.data(), p::kFrameLen, &fm));
  EXPECT_EQ(fm.heading_turns, 0x40000000u);
  EXPECT_EQ(fm.frame_flags & p::kFrameHeadingIgnored, p::kFrameHeadingIgnored);
  run_frame_slots();
  app_->poll();
  ASSERT_TRUE(p::parse_frame(one_reply(p::msg::kFrame).payload.data(), p::kFrameLen, &fm));
  EXPECT_EQ(fm.frame_flags & p::kFrameHeadingIgnored, 0);
}

}  // namespace
