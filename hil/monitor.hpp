// MonitorState: what `hypercube monitor` shows of a board in live mode (docs/monitor.md), built
// from the FRAMEs as they arrive: the last frame's per-carrier results (position, S_phi, S_psi,
// flags, lock), the position trail, the frame period and rate on the board's clock, the link
// counters of both ends, and whether a recording runs. snapshot() is the JSON the web page
// draws; status_line() the one-line terminal view. Thread-safe: one thread feeds frames, others
// read snapshots.
#ifndef HC_HIL_MONITOR_HPP
#define HC_HIL_MONITOR_HPP

#include <cstdint>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

#include "firmware/core/protocol.hpp"
#include "hil/session.hpp"

namespace hc::hil {

struct MonitorInfo {
  std::string board;                   // "virtual board /dev/pts/3", "/dev/ttyACM0"
  std::string firmware;                // "1.0.0 build 5be4b4db"
  std::string configuration;           // the EEPROM status text
  std::string drive;                   // the set driving the virtual board's pins, or ""
  int32_t z_um = 0;                    // the board's Z: the coverage area's scale
  double coverage_half_angle_deg = 0;  // coverage: |X|, |Y| <= Z tan(this)
};

// Flag names of one carrier's bits (fw::kFlag*), "weak,unlocked".
std::string flag_names(uint8_t flags);

class MonitorState {
 public:
  explicit MonitorState(MonitorInfo info, size_t trail_frames = 300);

  void on_frame(const proto::FrameMsg& f, double host_t_s, const LinkCounters& link);
  void set_recording(bool on, const std::string& path, uint64_t frames);
  void set_message(const std::string& text);  // the last event (recording started, link lost)

  uint64_t frames() const;
  // Frames per second over the last second of the board's clock (0 before two frames): the
  // board's own rate. (The snapshot also has the host's receive rate of the same frames, lower
  // when a virtual board cannot keep up with real time.)
  double frame_rate_hz() const;
  nlohmann::json snapshot() const;
  std::string status_line() const;

 private:
  struct Sample {
    uint64_t board_us;  // unwrapped
    double host_s;
  };
  double rate_locked() const;
  double host_rate_locked() const;  // the same frames per second of the host's receive clock

  MonitorInfo info_;
  size_t trail_cap_;
  mutable std::mutex mu_;
  uint64_t frames_ = 0, missing_ = 0;
  bool have_ = false;
  proto::FrameMsg last_{};
  double last_host_s_ = 0;
  uint64_t board_us_ = 0;
  uint32_t last_stamp_ = 0;
  double period_ms_ = 0;       // board clock, last frame to this one, per frame index step
  std::deque<Sample> window_;  // the last second of frames
  std::deque<std::array<int32_t, 2 * fw::kCarriers>> trail_;
  LinkCounters link_;
  bool recording_ = false;
  std::string record_path_, message_;
  uint64_t record_frames_ = 0;
};

}  // namespace hc::hil

#endif  // HC_HIL_MONITOR_HPP
