#include "firmware/app/board_app.hpp"

#include "firmware/version.hpp"

namespace hc {
namespace fw {

BoardApp::BoardApp(const Hal& hal, ConfigStore* store)
    : hal_(hal),
      store_(store),
      rx_(proto::kSideBoard),
      cfg_(proto::default_device_config()),
      staged_parts_(0),
      active_crc_(0),
      tx_seq_(0),
      mode_(proto::kModeIdle),
      eeprom_status_(proto::kEepromBlank),
      on_defaults_(true),
      waiting_prefill_(false),
      tx_drops_seen_(0),
      last_block_us_(0),
      heading_host_(0),
      frames_sent_(0),
      blocks_received_(0),
      max_cycles_(0),
      fifo_underruns_(0),
      fifo_overflows_(0),
      rx_rejected_seen_(0),
      rx_overruns_seen_(0),
      rx_overruns_(0),
      rx_overrun_pending_(false),
      heading_ignored_pending_(false),
      heading_ignored_(0) {}

void BoardApp::begin() {
  eeprom_status_ = store_->load(&cfg_);
  proto::put_device_config(cfg_, staged_);
  active_crc_ = proto::crc16(staged_, proto::kDeviceConfigLen);
  on_defaults_ = eeprom_status_ != proto::kEepromOk;
  set_mode(cfg_.boot_mode, true);
}

void BoardApp::reset_counters() {
  rx_.reset_counters();
  rx_rejected_seen_ = 0;
  block_gaps_.reset();
  frames_sent_ = 0;
  blocks_received_ = 0;
  max_cycles_ = 0;
  fifo_underruns_ = 0;
  fifo_overflows_ = 0;
  rx_overruns_ = 0;
  rx_overrun_pending_ = false;
  heading_ignored_pending_ = false;
  heading_ignored_ = 0;
}

// Bytes the receive ring lost cannot be NAKed by type and seq (their frame is damaged): one NAK
// kNakRxOverrun per look that finds new losses, a FRAME flag, and the STATUS counter.
void BoardApp::check_rx_overruns() {
  const uint16_t now = hal_.rx_overruns();
  const uint16_t lost = static_cast<uint16_t>(now - rx_overruns_seen_);
  if (lost == 0) return;
  rx_overruns_seen_ = now;
  const uint32_t sum = rx_overruns_ + lost;
  rx_overruns_ = sum < rx_overruns_ ? UINT32_C(0xFFFFFFFF) : sum;
  rx_overrun_pending_ = true;
  send_nak(0, 0, proto::kNakRxOverrun, static_cast<uint8_t>(lost > 255u ? 255u : lost));
}

uint32_t BoardApp::frame_heading(uint32_t host, bool from_block, uint8_t* flags) {
  if (cfg_.heading_source == proto::kHeadingFromHost) return host;
  if ((from_block && host != cfg_.heading_fixed_turns) || heading_ignored_pending_) {
    heading_ignored_pending_ = false;
    *flags |= proto::kFrameHeadingIgnored;
    proto::sat_inc(&heading_ignored_);
  }
  return cfg_.heading_fixed_turns;
}

void BoardApp::on_byte(uint8_t b) {
  if (rx_.push(b)) {
    handle();
    return;
  }
  // A frame with a good CRC but an unknown type or a wrong length: tell the host which one.
  const proto::RxCounters& c = rx_.counters();
  const uint32_t rejected = c.unknown_type + c.bad_length;
  if (rejected != rx_rejected_seen_) {
    const bool unknown =
        c.unknown_type != 0 &&
        proto::expected_payload_len(proto::kSideBoard, rx_.rejected_type(), 0, 0) == -1;
    rx_rejected_seen_ = rejected;
    send_nak(rx_.rejected_type(), rx_.rejected_seq(),
             unknown ? proto::kNakUnknownType : proto::kNakBadLength, 0);
  }
}

bool BoardApp::emit(uint16_t n) {
  if (n == 0) return false;  // cannot happen for the fixed layouts: kMaxWireFrame fits all
  tx_seq_ = static_cast<uint16_t>(tx_seq_ + 1u);
  return hal_.send(tx_, n);
}

void BoardApp::send_ack() {
  proto::AckMsg a;
  a.ref_type = rx_.type();
  a.ref_seq = rx_.seq();
  emit(proto::encode_ack(a, tx_seq_, tx_, sizeof tx_));
}

void BoardApp::send_nak(uint8_t type, uint16_t seq, uint8_t reason, uint8_t detail) {
  proto::NakMsg m;
  m.ref_type = type;
  m.ref_seq = seq;
  m.reason = reason;
  m.detail = detail;
  emit(proto::encode_nak(m, tx_seq_, tx_, sizeof tx_));
}

void BoardApp::send_config(uint8_t result, uint8_t first_bad) {
  proto::ConfigMsg m;
  m.result = result;
  m.first_bad = first_bad;
  m.config = cfg_;
  emit(proto::encode_config(m, tx_seq_, tx_, sizeof tx_));
}

void BoardApp::send_hello(uint32_t nonce) {
  proto::HelloResp h;
  h.nonce = nonce;
  h.protocol_version = proto::kProtocolVersion;
  h.fw_major = kFirmwareVersionMajor;
  h.fw_minor = kFirmwareVersionMinor;
  h.fw_patch = kFirmwareVersionPatch;
  bool end = false;
  for (uint8_t i = 0; i < proto::kBuildIdBytes; ++i) {
    const char ch = i + 1u < sizeof kFirmwareBuildId ? kFirmwareBuildId[i] : '\0';
    if (ch == '\0') end = true;
    h.build_id[i] = end ? 0 : static_cast<uint8_t>(ch);
  }
  h.eeprom_status = eeprom_status_;
  h.mode = mode_;
  h.reset_flags = hal_.reset_flags;
  h.max_block_codes = kConversionsPerFrame;
  h.fifo_capacity = static_cast<uint16_t>(kBlockFifoDepth * kConversionsPerFrame);
  emit(proto::encode_hello_resp(h, tx_seq_, tx_, sizeof tx_));
}

void BoardApp::send_status(uint8_t part) {
  const proto::RxCounters& c = rx_.counters();
  proto::StatusMsg s;
  s.uptime_ms = hal_.millis();
  s.mode = mode_;
  s.eeprom_status = eeprom_status_;
  s.fifo_level = fifo_level_codes();
  s.frames_sent = frames_sent_;
  s.blocks_received = blocks_received_;
  s.max_cycles = max_cycles_;
  s.rx_ok = c.ok;
  s.rx_crc = c.crc;
  s.rx_truncated = c.truncated;
  s.rx_malformed = c.malformed;
  s.rx_oversized = c.oversized;
  s.rx_unknown_type = c.unknown_type;
  s.rx_bad_length = c.bad_length;
  s.block_gaps = block_gaps_.missing();
  s.fifo_underruns = fifo_underruns_;
  s.fifo_overflows = fifo_overflows_;
  s.tx_drops = hal_.tx_drops();
  s.rx_overruns = rx_overruns_;
  s.heading_ignored = heading_ignored_;
  uint8_t record[proto::kStatusRecordLen];
  proto::put_status_record(s, record);
  proto::StatusPart sp;
  sp.ref_seq = rx_.seq();
  sp.part = part;
  const uint8_t* half = record + part * proto::kStatusPartBytes;
  for (uint8_t i = 0; i < proto::kStatusPartBytes; ++i) sp.bytes[i] = half[i];
  emit(proto::encode_status(sp, tx_seq_, tx_, sizeof tx_));
}

void BoardApp::on_set_config() {
  proto::SetConfigPart m;
  if (!proto::parse_set_config(rx_.payload(), rx_.payload_len(), &m)) return;  // length checked
  if (m.part >= proto::kConfigParts) {
    send_nak(proto::msg::kSetConfig, rx_.seq(), proto::kNakBadValue, 0);
    return;
  }
  uint8_t* d = staged_ + m.part * proto::kConfigPartBytes;
  for (uint8_t i = 0; i < proto::kConfigPartBytes; ++i) d[i] = m.bytes[i];
  staged_parts_ = static_cast<uint8_t>(staged_parts_ | (1u << m.part));
  send_ack();
}

// Idempotent: a COMMIT_CONFIG sent again (its reply lost) finds the same staged image and gives
// the same reply.
void BoardApp::on_commit_config() {
  proto::CommitConfigMsg m;
  if (!proto::parse_commit_config(rx_.payload(), rx_.payload_len(), &m)) return;
  if (proto::crc16(staged_, proto::kDeviceConfigLen) != m.crc) {
    send_nak(proto::msg::kCommitConfig, rx_.seq(), proto::kNakConfigCrc, staged_parts_);
    return;
  }
  proto::DeviceConfig c;
  proto::read_device_config(staged_, &c);
  proto::ConfigResultMsg r;
  r.ref_seq = rx_.seq();
  r.first_bad = 0;
  r.result = proto::check_device_config(c, &r.first_bad);
  if (r.result == kCheckOk) {
    cfg_ = c;
    active_crc_ = m.crc;   // put_device_config(read_device_config(x)) == x for every image
    on_defaults_ = false;  // the host's configuration, whatever the EEPROM held
  }
  staged_parts_ = 0;
  r.crc = active_crc_;
  emit(proto::encode_config_result(r, tx_seq_, tx_, sizeof tx_));
}

void BoardApp::set_mode(uint8_t mode, bool reset) {
  hal_.schedule_stop();
  FrameInputs stale;
  hal_.take_frame(&stale);  // a frame closed just before the stop belongs to the old mode
  fifo_.clear();            // the consumer (slot ISR) is stopped
  if (reset) reset_counters();
  mode_ = mode;
  waiting_prefill_ = false;
  if (mode == proto::kModeLive) {
    hal_.schedule_start(SlotEngine::kSourceAdc, cfg_, &fifo_);
  } else if (mode == proto::kModeHilRealtime) {
    waiting_prefill_ = true;
  }
}

void BoardApp::handle() {
  const uint8_t type = rx_.type();
  const uint8_t* p = rx_.payload();
  const uint8_t n = rx_.payload_len();
  const bool timer_mode = mode_ == proto::kModeLive || mode_ == proto::kModeHilRealtime;
  switch (type) {
    case proto::msg::kHello: {
      proto::HelloReq h;
      if (proto::parse_hello(p, n, &h)) send_hello(h.nonce);
      break;
    }
    case proto::msg::kGetConfig: {
      uint8_t bad = 0;
      const uint8_t r = proto::check_device_config(cfg_, &bad);
      send_config(r, bad);
      break;
    }
    case proto::msg::kSetConfig:
    case proto::msg::kCommitConfig:
      if (timer_mode)
        send_nak(type, rx_.seq(), proto::kNakWrongMode, mode_);
      else if (type == proto::msg::kSetConfig)
        on_set_config();
      else
        on_commit_config();
      break;
    case proto::msg::kSaveConfig:
      if (timer_mode) {
        send_nak(type, rx_.seq(), proto::kNakWrongMode, mode_);
      } else if (store_->save(cfg_)) {
        eeprom_status_ = proto::kEepromOk;
        send_ack();
      } else {
        send_nak(type, rx_.seq(), proto::kNakEeprom, 0);
      }
      break;
    case proto::msg::kSetMode: {
      proto::SetModeMsg m;
      if (!proto::parse_set_mode(p, n, &m)) break;
      if (!proto::mode_valid(m.mode)) {
        send_nak(type, rx_.seq(), proto::kNakBadValue, 0);
        break;
      }
      set_mode(m.mode, (m.flags & proto::kSetModeReset) != 0);
      send_ack();
      break;
    }
    case proto::msg::kSamples:
      on_samples();
      break;
    case proto::msg::kHeading: {
      proto::HeadingMsg h;
      if (!proto::parse_heading(p, n, &h)) break;
      heading_host_ = h.heading_turns;
      if (cfg_.heading_source == proto::kHeadingFixed &&
          h.heading_turns != cfg_.heading_fixed_turns)
        heading_ignored_pending_ = true;
      break;
    }
    case proto::msg::kGetStatus: {
      proto::GetStatusMsg g;
      if (!proto::parse_get_status(p, n, &g)) break;
      if (g.part >= proto::kStatusParts)
        send_nak(type, rx_.seq(), proto::kNakBadValue, 0);
      else
        send_status(g.part);
      break;
    }
    default:
      break;  // the decoder only delivers the board's types
  }
}

void BoardApp::on_samples() {
  const uint8_t* p = rx_.payload();
  proto::SamplesHeader h;
  if (!proto::parse_samples_header(p, rx_.payload_len(), &h)) {
    send_nak(proto::msg::kSamples, rx_.seq(), proto::kNakBadValue,
             static_cast<uint8_t>(rx_.payload_len() - 1u));  // non-zero pad bits
    return;
  }
  if (mode_ != proto::kModeHilRealtime && mode_ != proto::kModeHilLockstep) {
    send_nak(proto::msg::kSamples, rx_.seq(), proto::kNakWrongMode, mode_);
    return;
  }
  if (h.count != kConversionsPerFrame) {
    send_nak(proto::msg::kSamples, rx_.seq(), proto::kNakBadBlock, h.count);
    return;
  }
  proto::sat_inc(&blocks_received_);
  const bool gap = block_gaps_.observe(h.frame_index) != 0;
  heading_host_ = h.heading_turns;
  const uint8_t* packed = p + proto::kSamplesHeaderBytes;
  if (mode_ == proto::kModeHilLockstep) {
    FrameInputs in;
    in.acc.reset();
    for (uint8_t i = 0; i < kConversionsPerFrame; ++i) {
      in.acc.add(conversion_channel(i), proto::unpack_code(packed, i));
    }
    in.lock_bits = h.lock_bits;
    in.heading_turns = h.heading_turns;
    in.input_flags = 0;
    in.fifo_level = 0;
    in.frame_index = h.frame_index;
    in.gap_before = gap;
    in.t_us = hal_.micros();
    uint8_t flags = 0;
    const uint32_t heading = frame_heading(h.heading_turns, true, &flags);
    send_frame(in, heading, flags);
    return;
  }
  SampleBlock* b = fifo_.reserve();
  if (!b) {
    proto::sat_inc(&fifo_overflows_);
    send_nak(proto::msg::kSamples, rx_.seq(), proto::kNakFifoFull, 0);
    return;
  }
  for (uint8_t i = 0; i < kConversionsPerFrame; ++i) b->code[i] = proto::unpack_code(packed, i);
  b->frame_index = h.frame_index;
  b->heading_turns = h.heading_turns;
  b->lock_bits = h.lock_bits;
  b->gap_before = gap;
  fifo_.commit();
  last_block_us_ = hal_.micros();
  if (waiting_prefill_ && fifo_.level() >= kRealtimePrefill) {
    waiting_prefill_ = false;
    hal_.schedule_start(SlotEngine::kSourceFifo, cfg_, &fifo_);
  }
}

void BoardApp::poll() {
  check_rx_overruns();
  if (waiting_prefill_ && fifo_.level() > 0 &&
      hal_.micros() - last_block_us_ >= kRealtimePrefillTimeoutUs) {
    waiting_prefill_ = false;
    hal_.schedule_start(SlotEngine::kSourceFifo, cfg_, &fifo_);
  }
  FrameInputs in;
  if (!hal_.take_frame(&in)) return;
  uint8_t flags = 0;
  if (in.input_flags & kInputUnderrun) {
    flags |= proto::kFrameUnderrun;
    proto::sat_inc(&fifo_underruns_);
  }
  const bool from_block = mode_ == proto::kModeHilRealtime && !(in.input_flags & kInputUnderrun);
  const uint32_t heading =
      frame_heading(from_block ? in.heading_turns : heading_host_, from_block, &flags);
  send_frame(in, heading, flags);
}

void BoardApp::send_frame(const FrameInputs& in, uint32_t heading, uint8_t extra_flags) {
  check_rx_overruns();  // lockstep processes blocks from on_byte(), between poll()s
  const bool locked[kCarriers] = {(in.lock_bits & 1u) != 0, (in.lock_bits & 2u) != 0};
  FrameOutput out;
  const uint32_t t0 = hal_.cycles();
  process_frame(cfg_.pipeline, in.acc, locked, heading, out);
  const uint32_t t1 = hal_.cycles();
  const uint32_t raw = t1 - t0;
  const uint32_t cycles = raw > hal_.probe_overhead ? raw - hal_.probe_overhead : 0;
  if (cycles > max_cycles_) max_cycles_ = cycles;

  const proto::RxCounters& c = rx_.counters();
  proto::FrameMsg m;
  m.frame_index = in.frame_index;
  m.timestamp_us = in.t_us;
  m.cycles = cycles;
  m.fifo_level = static_cast<uint16_t>(in.fifo_level * kConversionsPerFrame);
  m.mode = mode_;
  m.frame_flags = extra_flags;
  if (in.gap_before) m.frame_flags |= proto::kFrameBlockGap;
  if (on_defaults_) m.frame_flags |= proto::kFrameDefaults;
  if (rx_overrun_pending_) {
    m.frame_flags |= proto::kFrameRxOverrun;
    rx_overrun_pending_ = false;
  }
  const uint16_t drops = hal_.tx_drops();
  if (drops != tx_drops_seen_) {
    m.frame_flags |= proto::kFrameTxDrop;
    tx_drops_seen_ = drops;
  }
  m.heading_turns = heading;
  m.rx_crc = proto::sat_u16(c.crc);
  m.rx_framing = proto::sat_u16(c.truncated + c.malformed + c.oversized);
  m.rx_rejected = proto::sat_u16(c.unknown_type + c.bad_length);
  m.block_gaps = proto::sat_u16(block_gaps_.missing());
  m.fifo_underruns = proto::sat_u16(fifo_underruns_);
  m.tx_drops = drops;
  for (uint8_t k = 0; k < kCarriers; ++k) m.carrier[k] = proto::carrier_result(out.carrier[k]);
  if (emit(proto::encode_frame(m, tx_seq_, tx_, sizeof tx_))) proto::sat_inc(&frames_sent_);
}

}  // namespace fw
}  // namespace hc
