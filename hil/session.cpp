#include "hil/session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>

namespace hc::hil {

namespace p = hc::proto;
using std::chrono::milliseconds;
using clock_type = std::chrono::steady_clock;

std::string eeprom_status_text(uint8_t status) {
  switch (status) {
    case p::kEepromOk:
      return "configuration loaded from EEPROM";
    case p::kEepromBlank:
      return "running on defaults: the EEPROM is blank (never saved)";
    case p::kEepromBadCrc:
      return "running on defaults: the EEPROM image has a bad CRC (reset during a save?)";
    case p::kEepromBadVersion:
      return "running on defaults: the EEPROM image is of another layout version";
    case p::kEepromBadConfig:
      return "running on defaults: the EEPROM image fails the configuration check";
    default:
      return "unknown EEPROM status " + std::to_string(status);
  }
}

std::string mode_name(uint8_t mode) {
  switch (mode) {
    case p::kModeIdle:
      return "idle";
    case p::kModeLive:
      return "live";
    case p::kModeHilRealtime:
      return "realtime";
    case p::kModeHilLockstep:
      return "lockstep";
    default:
      return "mode " + std::to_string(mode);
  }
}

std::string nak_text(const p::NakMsg& nak) {
  switch (nak.reason) {
    case p::kNakBadLength:
      return "bad length";
    case p::kNakUnknownType:
      return "unknown type";
    case p::kNakBadValue:
      return "bad value at payload offset " + std::to_string(nak.detail);
    case p::kNakWrongMode:
      return "not allowed in the board's current mode (" + mode_name(nak.detail) + ")";
    case p::kNakFifoFull:
      return "FIFO full, block dropped";
    case p::kNakEeprom:
      return "the EEPROM write did not verify";
    case p::kNakBadBlock:
      return "SAMPLES count " + std::to_string(nak.detail) + " differs from the board's schedule";
    case p::kNakConfigCrc:
      return "the staged configuration's CRC differs from the one committed (parts staged: mask " +
             std::to_string(nak.detail) + "; did the board reset?)";
    case p::kNakRxOverrun:
      return "the board's receive ring overflowed (" + std::to_string(nak.detail) +
             (nak.detail == 255 ? "+" : "") +
             " bytes lost): the host sent faster than the board reads (in lockstep: more "
             "blocks in flight than the lockstep window, docs/protocol.md §6)";
    default:
      return "reason " + std::to_string(nak.reason);
  }
}

Session::Session(Transport& transport, std::string port)
    : transport_(transport), port_(std::move(port)), t0_(clock_type::now()) {}

double Session::now_s() const {
  return std::chrono::duration<double>(clock_type::now() - t0_).count();
}

void Session::set_reply_policy(milliseconds reply_timeout, int retries) {
  reply_timeout_ = reply_timeout;
  retries_ = retries;
}

void Session::send_raw(const uint8_t* bytes, size_t n) {
  try {
    transport_.write(bytes, n);
  } catch (const TransportClosed& e) {
    throw SessionError(SessionErrorKind::Closed, port_ + ": the link closed (" + e.what() + ")");
  }
  counters_.bytes_sent += n;
}

template <typename F, typename M>
uint16_t Session::send(F encode, const M& m) {
  uint8_t buf[p::kMaxWireFrame];
  const uint16_t seq = seq_++;
  const uint16_t n = encode(m, seq, buf, sizeof buf);
  send_raw(buf, n);
  return seq;
}

uint16_t Session::send_empty(uint8_t type) {
  uint8_t buf[p::kMaxWireFrame];
  const uint16_t seq = seq_++;
  const uint16_t n = p::encode_empty(type, seq, buf, sizeof buf);
  send_raw(buf, n);
  return seq;
}

uint16_t Session::send_samples(const p::SamplesMsg& block) {
  return send(p::encode_samples, block);
}

uint16_t Session::send_heading(uint32_t heading_turns) {
  return send(p::encode_heading, p::HeadingMsg{heading_turns});
}

bool Session::pump(milliseconds timeout) {
  uint8_t buf[1024];
  size_t n = 0;
  try {
    n = transport_.read(buf, sizeof buf, timeout);
  } catch (const TransportClosed& e) {
    throw SessionError(SessionErrorKind::Closed, port_ + ": the link closed (" + e.what() + ")");
  }
  counters_.bytes_received += n;
  bool got = false;
  const double t = now_s();
  for (size_t i = 0; i < n; ++i) {
    if (!decoder_.push(buf[i])) continue;
    Message m;
    m.type = decoder_.type();
    m.seq = decoder_.seq();
    m.payload.assign(decoder_.payload(), decoder_.payload() + decoder_.payload_len());
    m.host_time_s = t;
    if (seq_started_) board_seq_.observe(m.seq);
    if (m.type == p::msg::kNak) ++counters_.naks;
    queue_.push_back(std::move(m));
    got = true;
  }
  counters_.rx = decoder_.counters();
  counters_.board_seq_missing = board_seq_.missing();
  counters_.board_seq_gaps = board_seq_.gaps();
  counters_.board_seq_repeats = board_seq_.repeats();
  return got;
}

size_t Session::poll() {
  while (pump(milliseconds(0))) {
  }
  return queue_.size();
}

std::optional<Message> Session::receive(milliseconds timeout) {
  const auto deadline = clock_type::now() + timeout;
  while (queue_.empty()) {
    const auto left = std::chrono::duration_cast<milliseconds>(deadline - clock_type::now());
    if (left.count() <= 0) {
      poll();
      break;
    }
    pump(left);
  }
  if (queue_.empty()) return std::nullopt;
  Message m = std::move(queue_.front());
  queue_.pop_front();
  return m;
}

BoardInfo Session::handshake(const HandshakeTiming& timing) {
  const auto start = clock_type::now();
  BoardInfo info;
  const auto elapsed = [&] { return clock_type::now() - start; };
  if (timing.boot_wait.count() > 0) std::this_thread::sleep_for(timing.boot_wait);
  transport_.flush();
  // Bytes of a frame begun before the reset are noise: start the decoder afresh.
  decoder_ = p::Decoder(p::kSideHost);
  queue_.clear();
  std::vector<uint32_t> nonces;
  uint32_t counter = 0x22000000u;
  while (elapsed() < timing.timeout) {
    const auto burst_end = clock_type::now() + timing.hello_burst;
    while (clock_type::now() < burst_end && elapsed() < timing.timeout) {
      const uint32_t nonce = p::hello_nonce(counter++);
      nonces.push_back(nonce);
      const uint8_t zeros[2] = {0, 0};
      send_raw(zeros, 2);
      send(p::encode_hello, p::HelloReq{p::kProtocolVersion, nonce});
      ++info.hellos_sent;
      const auto retry_end = clock_type::now() + timing.hello_retry;
      while (clock_type::now() < retry_end) {
        const auto left = std::chrono::duration_cast<milliseconds>(retry_end - clock_type::now());
        pump(std::max(left, milliseconds(1)));
        while (!queue_.empty()) {
          const Message m = std::move(queue_.front());
          queue_.pop_front();
          p::HelloResp r{};
          if (m.type != p::msg::kHelloResp ||
              !p::parse_hello_resp(m.payload.data(), static_cast<uint16_t>(m.payload.size()), &r))
            continue;  // e.g. FRAMEs of a board that boots into live mode
          if (std::find(nonces.begin(), nonces.end(), r.nonce) == nonces.end()) continue;
          info.hello = r;
          info.handshake_s = std::chrono::duration<double>(elapsed()).count();
          info.firmware_version = std::to_string(r.fw_major) + "." + std::to_string(r.fw_minor) +
                                  "." + std::to_string(r.fw_patch);
          const char* id = reinterpret_cast<const char*>(r.build_id);
          info.build_id.assign(id, ::strnlen(id, p::kBuildIdBytes));
          info.eeprom_status = eeprom_status_text(r.eeprom_status);
          if (r.protocol_version != p::kProtocolVersion) {
            throw SessionError(
                SessionErrorKind::VersionMismatch,
                port_ + " runs firmware " + info.firmware_version + " (build " + info.build_id +
                    ") speaking protocol version " + std::to_string(r.protocol_version) +
                    ", but this host speaks protocol version " +
                    std::to_string(p::kProtocolVersion) +
                    ": flash the firmware built from this tree (cmake --build ... --target "
                    "firmware_flash) or use the matching hypercube");
          }
          board_seq_.reset();
          board_seq_.observe(m.seq);
          seq_started_ = true;
          decoder_.reset_counters();  // count the run's link, not the boot noise
          counters_ = LinkCounters{};
          return info;
        }
      }
    }
    // The bootloader may have caught a byte: let it time out and start the application.
    const auto quiet_end =
        std::min(clock_type::now() + timing.bootloader_quiet, start + timing.timeout);
    while (clock_type::now() < quiet_end) {
      pump(std::chrono::duration_cast<milliseconds>(quiet_end - clock_type::now()) +
           milliseconds(1));
      queue_.clear();
    }
    if (elapsed() < timing.timeout) transport_.flush();
  }
  const auto secs = std::chrono::duration_cast<std::chrono::seconds>(timing.timeout).count();
  throw SessionError(SessionErrorKind::NoAnswer,
                     "no HELLO response from " + port_ + " within " + std::to_string(secs) +
                         " s (" + std::to_string(info.hellos_sent) +
                         " HELLOs sent; firmware flashed? 500000 baud? another program on the "
                         "port?)");
}

Message Session::request(const std::function<uint16_t()>& resend,
                         const std::function<bool(const Message&, uint16_t)>& accept,
                         const char* what) {
  std::vector<uint16_t> seqs;
  for (int attempt = 0; attempt <= retries_; ++attempt) {
    if (attempt > 0) ++counters_.retries;
    seqs.push_back(resend());
    const auto deadline = clock_type::now() + reply_timeout_;
    while (true) {
      for (auto it = queue_.begin(); it != queue_.end(); ++it) {
        if (std::none_of(seqs.begin(), seqs.end(), [&](uint16_t q) { return accept(*it, q); }))
          continue;
        Message m = std::move(*it);
        queue_.erase(it);
        return m;
      }
      const auto left = std::chrono::duration_cast<milliseconds>(deadline - clock_type::now());
      if (left.count() <= 0) break;
      pump(left);
    }
  }
  throw SessionError(SessionErrorKind::Timeout, std::string("no reply to ") + what + " from " +
                                                    port_ + " after " +
                                                    std::to_string(retries_ + 1) + " attempts of " +
                                                    std::to_string(reply_timeout_.count()) +
                                                    " ms (board reset or link down?)");
}

namespace {

// ACK or NAK of the request with `seq` (NAK: throws Refused).
bool ack_for(const Message& m, uint8_t type, uint16_t seq, const std::string& port,
             const char* what) {
  if (m.type == p::msg::kAck) {
    p::AckMsg a{};
    return p::parse_ack(m.payload.data(), static_cast<uint16_t>(m.payload.size()), &a) &&
           a.ref_type == type && a.ref_seq == seq;
  }
  if (m.type == p::msg::kNak) {
    p::NakMsg n{};
    if (p::parse_nak(m.payload.data(), static_cast<uint16_t>(m.payload.size()), &n) &&
        n.ref_type == type && n.ref_seq == seq)
      throw SessionError(SessionErrorKind::Refused, port + " refused " + what + ": " + nak_text(n));
  }
  return false;
}

}  // namespace

proto::ConfigMsg Session::get_config() {
  const Message m =
      request([&] { return send_empty(p::msg::kGetConfig); },
              [](const Message& x, uint16_t) { return x.type == p::msg::kConfig; }, "GET_CONFIG");
  p::ConfigMsg c{};
  p::parse_config(m.payload.data(), static_cast<uint16_t>(m.payload.size()), &c);
  return c;
}

proto::ConfigResultMsg Session::set_config(const p::DeviceConfig& config) {
  uint8_t image[p::kDeviceConfigLen];
  p::put_device_config(config, image);
  for (uint8_t part = 0; part < p::kConfigParts; ++part) {
    const p::SetConfigPart m = p::config_part(image, part);
    request([&] { return send(p::encode_set_config, m); },
            [&](const Message& x, uint16_t seq) {
              return ack_for(x, p::msg::kSetConfig, seq, port_, "SET_CONFIG");
            },
            "SET_CONFIG");
  }
  const uint16_t crc = p::crc16(image, p::kDeviceConfigLen);
  p::ConfigResultMsg r{};
  request([&] { return send(p::encode_commit_config, p::CommitConfigMsg{crc}); },
          [&](const Message& x, uint16_t seq) {
            if (x.type != p::msg::kConfigResult)
              return ack_for(x, p::msg::kCommitConfig, seq, port_, "COMMIT_CONFIG");
            return p::parse_config_result(x.payload.data(), static_cast<uint16_t>(x.payload.size()),
                                          &r) &&
                   r.ref_seq == seq;
          },
          "COMMIT_CONFIG");
  if (r.result != 0)
    throw SessionError(SessionErrorKind::Refused,
                       port_ + " rejected the configuration: check code " +
                           std::to_string(r.result) + ", first bad item " +
                           std::to_string(r.first_bad) + " (docs/protocol.md §5)");
  if (r.crc != crc) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "configuration CRC 0x%04X after the commit, 0x%04X sent", r.crc,
                  crc);
    throw SessionError(SessionErrorKind::Refused, port_ + " reports " + buf);
  }
  return r;
}

void Session::save_config() {
  const auto saved = reply_timeout_;
  reply_timeout_ = std::max(reply_timeout_, milliseconds(2000));  // EEPROM writes take ~0.5 s
  try {
    request([&] { return send_empty(p::msg::kSaveConfig); },
            [&](const Message& x, uint16_t seq) {
              return ack_for(x, p::msg::kSaveConfig, seq, port_, "SAVE_CONFIG");
            },
            "SAVE_CONFIG");
  } catch (...) {
    reply_timeout_ = saved;
    throw;
  }
  reply_timeout_ = saved;
}

void Session::set_mode(uint8_t mode, bool reset_counters) {
  const p::SetModeMsg sm{mode, static_cast<uint8_t>(reset_counters ? p::kSetModeReset : 0)};
  request([&] { return send(p::encode_set_mode, sm); },
          [&](const Message& x, uint16_t seq) {
            return ack_for(x, p::msg::kSetMode, seq, port_, "SET_MODE");
          },
          "SET_MODE");
}

proto::StatusMsg Session::get_status() {
  uint8_t record[p::kStatusRecordLen];
  for (uint8_t part = 0; part < p::kStatusParts; ++part) {
    p::StatusPart sp{};
    request([&] { return send(p::encode_get_status, p::GetStatusMsg{part}); },
            [&](const Message& x, uint16_t seq) {
              if (x.type != p::msg::kStatus)
                return ack_for(x, p::msg::kGetStatus, seq, port_, "GET_STATUS");
              return p::parse_status(x.payload.data(), static_cast<uint16_t>(x.payload.size()),
                                     &sp) &&
                     sp.ref_seq == seq && sp.part == part;
            },
            "GET_STATUS");
    std::copy_n(sp.bytes, p::kStatusPartBytes, record + part * p::kStatusPartBytes);
  }
  p::StatusMsg s{};
  p::read_status_record(record, &s);
  return s;
}

std::optional<proto::FrameMsg> Session::exchange(const p::SamplesMsg& block, milliseconds timeout) {
  send_samples(block);
  const auto deadline = clock_type::now() + timeout;
  while (true) {
    for (auto it = queue_.begin(); it != queue_.end(); ++it) {
      p::FrameMsg f{};
      if (it->type != p::msg::kFrame ||
          !p::parse_frame(it->payload.data(), static_cast<uint16_t>(it->payload.size()), &f) ||
          f.frame_index != block.h.frame_index)
        continue;
      queue_.erase(it);
      return f;
    }
    const auto left = std::chrono::duration_cast<milliseconds>(deadline - clock_type::now());
    if (left.count() <= 0) return std::nullopt;
    pump(left);
  }
}

unsigned hello_attempts(const HandshakeTiming& t) {
  // handshake()'s schedule: after boot_wait, bursts of one HELLO every hello_retry for
  // hello_burst, each followed by bootloader_quiet, until timeout.
  const auto retry = std::max(t.hello_retry, milliseconds(1));
  unsigned n = 0;
  milliseconds at = t.boot_wait;
  while (at < t.timeout) {
    const milliseconds burst_end = at + t.hello_burst;
    for (; at < burst_end && at < t.timeout; at += retry) ++n;
    at = std::max(at, burst_end) + t.bootloader_quiet;
  }
  return n;
}

std::vector<LinkExchange> run_exchanges(const HandshakeTiming& timing, int retries) {
  const unsigned a = static_cast<unsigned>(std::max(retries, 0)) + 1u;
  const auto w = [](unsigned payload) {
    return unsigned{p::wire_len(static_cast<uint16_t>(payload))};
  };
  return {
      {"HELLO", w(p::kHelloReqLen) + w(p::kHelloRespLen), hello_attempts(timing), 1},
      {"SET_MODE", w(p::kSetModeLen) + w(p::kAckLen), a, 3},
      {"SET_CONFIG part", w(p::kSetConfigLen) + w(p::kAckLen), a, p::kConfigParts},
      {"COMMIT_CONFIG", w(p::kCommitConfigLen) + w(p::kConfigResultLen), a, 1},
      {"GET_STATUS part", w(p::kGetStatusLen) + w(p::kStatusLen), a, p::kStatusParts},
  };
}

double config_failure_probability(double p, const std::vector<LinkExchange>& exchanges) {
  double sum = 0;
  for (const LinkExchange& e : exchanges) {
    const double lost = 1.0 - std::pow(1.0 - p, static_cast<double>(e.bytes));
    sum += static_cast<double>(e.count) * std::pow(lost, static_cast<double>(e.attempts));
  }
  return sum;
}

double max_fault_rate(const std::vector<LinkExchange>& exchanges, double bound) {
  double lo = 0.0, hi = 1.0;
  while (hi - lo > 1e-6) {
    const double mid = 0.5 * (lo + hi);
    (config_failure_probability(mid, exchanges) < bound ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace hc::hil
