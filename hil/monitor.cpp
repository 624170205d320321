#include "hil/monitor.hpp"

#include <cmath>
#include <cstdio>

namespace hc::hil {

std::string flag_names(uint8_t flags) {
  static const struct {
    uint8_t bit;
    const char* name;
  } kNames[] = {{fw::kFlagWeak, "weak"},           {fw::kFlagUnlocked, "unlocked"},
                {fw::kFlagSaturated, "saturated"}, {fw::kFlagZeroSum, "zero-sum"},
                {fw::kFlagBadCount, "bad-count"},  {fw::kFlagOverflow, "overflow"}};
  std::string s;
  for (const auto& n : kNames)
    if (flags & n.bit) s += (s.empty() ? "" : ",") + std::string(n.name);
  return s;
}

MonitorState::MonitorState(MonitorInfo info, size_t trail_frames)
    : info_(std::move(info)), trail_cap_(trail_frames) {}

void MonitorState::on_frame(const proto::FrameMsg& f, double host_t_s, const LinkCounters& link) {
  std::lock_guard<std::mutex> l(mu_);
  if (have_) {
    // uint32 differences: the board's microsecond clock wraps after 71.6 min.
    const uint32_t dt = f.timestamp_us - last_stamp_;
    const uint32_t di = f.frame_index - last_.frame_index;
    board_us_ += dt;
    if (di >= 1 && di < 0x80000000u) {
      period_ms_ = dt / 1000.0 / di;
      missing_ += di - 1;
    }
  }
  have_ = true;
  last_ = f;
  last_stamp_ = f.timestamp_us;
  last_host_s_ = host_t_s;
  link_ = link;
  ++frames_;
  window_.push_back({board_us_, host_t_s});
  while (window_.size() > 2 && board_us_ - window_.front().board_us > 1000000) window_.pop_front();
  std::array<int32_t, 2 * fw::kCarriers> p{};
  for (size_t k = 0; k < fw::kCarriers; ++k) {
    p[2 * k] = f.carrier[k].x_um;
    p[2 * k + 1] = f.carrier[k].y_um;
  }
  trail_.push_back(p);
  while (trail_.size() > trail_cap_) trail_.pop_front();
  if (recording_) ++record_frames_;
}

void MonitorState::set_recording(bool on, const std::string& path, uint64_t frames) {
  std::lock_guard<std::mutex> l(mu_);
  recording_ = on;
  record_path_ = path;
  record_frames_ = frames;
}

void MonitorState::set_message(const std::string& text) {
  std::lock_guard<std::mutex> l(mu_);
  message_ = text;
}

uint64_t MonitorState::frames() const {
  std::lock_guard<std::mutex> l(mu_);
  return frames_;
}

double MonitorState::rate_locked() const {
  if (window_.size() < 2) return 0;
  const double span_s =
      static_cast<double>(window_.back().board_us - window_.front().board_us) / 1e6;
  return span_s > 0 ? static_cast<double>(window_.size() - 1) / span_s : 0;
}

double MonitorState::host_rate_locked() const {
  if (window_.size() < 2) return 0;
  const double span_s = window_.back().host_s - window_.front().host_s;
  return span_s > 0 ? static_cast<double>(window_.size() - 1) / span_s : 0;
}

double MonitorState::frame_rate_hz() const {
  std::lock_guard<std::mutex> l(mu_);
  return rate_locked();
}

nlohmann::json MonitorState::snapshot() const {
  std::lock_guard<std::mutex> l(mu_);
  nlohmann::json carriers = nlohmann::json::array();
  for (int k = 0; k < fw::kCarriers; ++k) {
    const proto::CarrierResult& c = last_.carrier[k];
    carriers.push_back({{"x_um", c.x_um},
                        {"y_um", c.y_um},
                        {"s_phi", c.s_phi_q29 / 536870912.0},  // Q2.29
                        {"s_psi", c.s_psi_q29 / 536870912.0},
                        {"flags", c.flags},
                        {"flag_names", flag_names(c.flags)},
                        {"locked", (c.flags & fw::kFlagUnlocked) == 0}});
  }
  nlohmann::json trail = nlohmann::json::array();
  for (const auto& p : trail_) trail.push_back(p);
  const double z_m = info_.z_um / 1e6;
  const double half_m = z_m * std::tan(info_.coverage_half_angle_deg * M_PI / 180.0);
  return {
      {"board", info_.board},
      {"firmware", info_.firmware},
      {"configuration", info_.configuration},
      {"drive", info_.drive},
      {"coverage",
       {{"z_m", z_m}, {"half_angle_deg", info_.coverage_half_angle_deg}, {"half_width_m", half_m}}},
      {"frames", frames_},
      {"frames_missing", missing_},
      {"frame_index", last_.frame_index},
      {"board_time_s", static_cast<double>(board_us_) / 1e6},
      {"host_time_s", last_host_s_},
      {"frame_period_ms", period_ms_},
      {"frame_rate_hz", rate_locked()},
      {"host_rate_hz", host_rate_locked()},
      {"cycles", last_.cycles},
      {"mode", mode_name(last_.mode)},
      {"frame_flags", last_.frame_flags},
      {"carriers", carriers},
      {"trail_um", trail},
      {"link",
       {{"board_rx_crc", last_.rx_crc},
        {"board_rx_framing", last_.rx_framing},
        {"board_rx_rejected", last_.rx_rejected},
        {"board_tx_drops", last_.tx_drops},
        {"host_rx_ok", link_.rx.ok},
        {"host_rx_dropped", link_.rx_dropped()},
        {"host_board_seq_missing", link_.board_seq_missing},
        {"host_bytes_received", link_.bytes_received}}},
      {"recording", {{"active", recording_}, {"path", record_path_}, {"frames", record_frames_}}},
      {"message", message_}};
}

std::string MonitorState::status_line() const {
  std::lock_guard<std::mutex> l(mu_);
  char buf[512];
  int n = std::snprintf(buf, sizeof buf, "frame %u  %.1f Hz  period %.3f ms  missing %llu",
                        last_.frame_index, rate_locked(), period_ms_,
                        static_cast<unsigned long long>(missing_));
  for (int k = 0; k < fw::kCarriers && n < static_cast<int>(sizeof buf); ++k) {
    const proto::CarrierResult& c = last_.carrier[k];
    const std::string f = flag_names(c.flags);
    n += std::snprintf(buf + n, sizeof buf - static_cast<size_t>(n), "  c%d %+.4f %+.4f m %s", k,
                       c.x_um / 1e6, c.y_um / 1e6, f.empty() ? "ok" : f.c_str());
  }
  if (n < static_cast<int>(sizeof buf))
    n += std::snprintf(buf + n, sizeof buf - static_cast<size_t>(n),
                       "  link crc %u drop %u lost %u%s", static_cast<unsigned>(last_.rx_crc),
                       link_.rx_dropped(), link_.board_seq_missing, recording_ ? "  REC" : "");
  return buf;
}

}  // namespace hc::hil
