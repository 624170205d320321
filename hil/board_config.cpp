#include "hil/board_config.hpp"

#include <chrono>
#include <cstdio>
#include <thread>

#include "firmware/core/crc16.hpp"
#include "hil/open_transport.hpp"

namespace hc::hil {

namespace p = proto;

namespace {

const char* const kCoeffNames[5] = {"a1", "a2", "a3", "a4", "b"};

void put_axis(std::vector<std::pair<std::string, std::string>>& out, const std::string& prefix,
              const fw::AxisCoeffs& a) {
  const int32_t v[5] = {a.a1, a.a2, a.a3, a.a4, a.b};
  for (int m = 0; m < 5; ++m) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%ld (%.9g)", static_cast<long>(v[m]),
                  static_cast<double>(v[m]) / (1 << fw::kCoeffFracBits));
    out.emplace_back(prefix + " " + kCoeffNames[m], buf);
  }
}

est::AxisCoeffsRef axis_exact(const fw::AxisCoeffs& a) {
  const double s = 1.0 / (1 << fw::kCoeffFracBits);
  est::AxisCoeffsRef r;
  r.a1 = a.a1 * s;
  r.a2 = a.a2 * s;
  r.a3 = a.a3 * s;
  r.a4 = a.a4 * s;
  r.b = a.b * s;
  return r;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> config_fields(const p::DeviceConfig& c) {
  std::vector<std::pair<std::string, std::string>> f;
  for (int k = 0; k < fw::kCarriers; ++k) {
    put_axis(f, "carrier " + std::to_string(k) + " phi", c.pipeline.cal[k].phi);
    put_axis(f, "carrier " + std::to_string(k) + " psi", c.pipeline.cal[k].psi);
  }
  f.emplace_back("z_um", std::to_string(c.pipeline.z_um));
  f.emplace_back("min_sum", std::to_string(c.pipeline.min_sum));
  f.emplace_back("sat_code", std::to_string(c.pipeline.sat_code));
  f.emplace_back("expected_count", std::to_string(c.pipeline.expected_count));
  f.emplace_back("boot_mode", std::to_string(c.boot_mode) + " (" + mode_name(c.boot_mode) + ")");
  for (int ch = 0; ch < fw::kChannels; ++ch)
    f.emplace_back("adc_input[" + std::to_string(ch) + "]", std::to_string(c.adc_input[ch]));
  for (int k = 0; k < fw::kCarriers; ++k)
    f.emplace_back("lock_pin[" + std::to_string(k) + "]", c.lock_pin[k] == p::kLockPinNone
                                                              ? std::string("none")
                                                              : std::to_string(c.lock_pin[k]));
  f.emplace_back("lock_active_high", std::to_string(c.lock_active_high));
  f.emplace_back("heading_source", c.heading_source == p::kHeadingFixed
                                       ? std::string("0 (fixed)")
                                       : std::to_string(c.heading_source) + " (from the host)");
  f.emplace_back("heading_fixed_turns", std::to_string(c.heading_fixed_turns));
  return f;
}

std::vector<ConfigDifference> compare_configs(const p::DeviceConfig& want,
                                              const p::DeviceConfig& got) {
  const auto a = config_fields(want), b = config_fields(got);
  std::vector<ConfigDifference> d;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].second != b[i].second) d.push_back({a[i].first, a[i].second, b[i].second});
  return d;
}

uint16_t config_crc(const p::DeviceConfig& c) {
  uint8_t image[p::kDeviceConfigLen];
  p::put_device_config(c, image);
  return p::crc16(image, p::kDeviceConfigLen);
}

p::DeviceConfig with_calibration(const p::DeviceConfig& base, const sim::CalibrationFile& cal) {
  p::DeviceConfig c = base;
  for (const sim::CarrierCalibrationFit& k : cal.carriers) {
    if (k.carrier < 0 || k.carrier >= fw::kCarriers)
      throw BoardConfigError("calibration: carrier " + std::to_string(k.carrier) +
                             " does not exist (0 or 1)");
    c.pipeline.cal[k.carrier] = k.q24;
  }
  c.pipeline.z_um = cal.z_um;
  uint8_t bad = 0;
  const uint8_t rc = p::check_device_config(c, &bad);
  if (rc != fw::kCheckOk)
    throw BoardConfigError("the firmware would refuse this configuration: check code " +
                           std::to_string(rc) + ", first_bad " + std::to_string(bad) +
                           " (docs/protocol.md, the configuration check)");
  return c;
}

sim::CalibrationFile calibration_of(const p::DeviceConfig& c, const nlohmann::json& source) {
  sim::CalibrationFile f;
  f.source = source;
  f.z_um = c.pipeline.z_um;
  for (int k = 0; k < fw::kCarriers; ++k) {
    sim::CarrierCalibrationFit fit;
    fit.carrier = k;
    fit.q24 = c.pipeline.cal[k];
    fit.coeffs.phi = axis_exact(fit.q24.phi);
    fit.coeffs.psi = axis_exact(fit.q24.psi);
    // The doubles are exact multiples of 2^-24: a reader rounds them back to the same Q7.24.
    fit.method = "stored on the board";
    f.carriers.push_back(fit);
  }
  return f;
}

BoardSession::BoardSession(const BoardLinkOptions& o) : opts_(o) {
  link_ = open_board_link(opts_);
  connect();
}

BoardSession::~BoardSession() {
  session_.reset();
  if (link_.vboard) link_.vboard->stop();
}

void BoardSession::connect() {
  session_ = std::make_unique<Session>(*link_.transport, link_.name);
  info_ = session_->handshake(link_.timing);
}

bool BoardSession::reboot() {
  if (link_.vboard) {
    session_.reset();
    link_.vboard->reset();
    // The reset lands at the emulation's next 1 ms chunk: wait for it, so the handshake's first
    // HELLO cannot be answered by the firmware that was running before.
    const uint64_t resets = link_.vboard->stats().resets;
    for (int i = 0; i < 2000 && link_.vboard->stats().resets == resets; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (link_.vboard->stats().resets == resets)
      throw BoardConfigError(link_.name + ": the virtual board did not reset within 2 s");
    connect();
    return true;
  }
  if (transport_kind_for(opts_.port) != TransportKind::Serial) return false;
  session_.reset();
  link_.transport.reset();  // closing and opening the port pulses DTR: the Mega resets
  link_ = open_board_link(opts_);
  connect();
  return true;
}

BoardReport read_board(BoardSession& b) {
  BoardReport r;
  r.info = b.info();
  Session& s = b.session();
  r.config = s.get_config();
  r.crc = config_crc(r.config.config);
  r.status = s.get_status();
  r.link = s.counters();
  return r;
}

nlohmann::json report_json(const BoardReport& r) {
  nlohmann::json cfg = nlohmann::json::object();
  for (const auto& [k, v] : config_fields(r.config.config)) cfg[k] = v;
  char crc[8];
  std::snprintf(crc, sizeof crc, "0x%04X", r.crc);
  const p::StatusMsg& st = r.status;
  const LinkCounters& l = r.link;
  return {{"board",
           {{"firmware", r.info.firmware_version},
            {"build_id", r.info.build_id},
            {"protocol", r.info.hello.protocol_version},
            {"mode_at_connect", mode_name(r.info.hello.mode)},
            {"reset_flags", r.info.hello.reset_flags}}},
          {"eeprom", {{"status", r.info.hello.eeprom_status}, {"text", r.info.eeprom_status}}},
          {"configuration",
           {{"check", r.config.result},
            {"first_bad", r.config.first_bad},
            {"crc", crc},
            {"fields", cfg},
            {"calibration", sim::calibration_to_json(calibration_of(r.config.config, {}))}}},
          {"board_counters",
           {{"uptime_ms", st.uptime_ms},
            {"frames_sent", st.frames_sent},
            {"blocks_received", st.blocks_received},
            {"max_cycles", st.max_cycles},
            {"rx_ok", st.rx_ok},
            {"rx_crc", st.rx_crc},
            {"rx_truncated", st.rx_truncated},
            {"rx_malformed", st.rx_malformed},
            {"rx_oversized", st.rx_oversized},
            {"rx_unknown_type", st.rx_unknown_type},
            {"rx_bad_length", st.rx_bad_length},
            {"block_gaps", st.block_gaps},
            {"fifo_underruns", st.fifo_underruns},
            {"fifo_overflows", st.fifo_overflows},
            {"tx_drops", st.tx_drops},
            {"rx_overruns", st.rx_overruns},
            {"heading_ignored", st.heading_ignored}}},
          {"host_counters",
           {{"rx_ok", l.rx.ok},
            {"rx_dropped", l.rx_dropped()},
            {"board_seq_missing", l.board_seq_missing},
            {"retries", l.retries},
            {"naks", l.naks},
            {"bytes_sent", l.bytes_sent},
            {"bytes_received", l.bytes_received}}}};
}

StoreResult store_config(BoardSession& b, const p::DeviceConfig& c) {
  {
    Session& s = b.session();
    s.set_mode(p::kModeIdle, false);
    s.set_config(c);
    s.save_config();
  }
  StoreResult r;
  r.rebooted = b.reboot();
  r.after = b.info();
  b.session().set_mode(p::kModeIdle, false);
  r.read_back = b.session().get_config().config;
  r.crc = config_crc(r.read_back);
  r.differences = compare_configs(c, r.read_back);
  return r;
}

}  // namespace hc::hil
