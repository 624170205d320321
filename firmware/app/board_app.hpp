// The firmware's application: the link's message handler (firmware/core/protocol.hpp,
// docs/protocol.md), the four modes and frame assembly (FrameAccumulator -> fw::process_frame ->
// FRAME). Pure C++ (gnu++11, no C++ library): everything that touches the hardware goes through
// the Hal's function pointers (firmware/main.cpp binds them to firmware/avr/; the host tests to
// their own byte buffers and a software slot clock), so the same code runs in both.
//
// Modes (SET_MODE; the configuration's boot_mode at reset):
//  * idle: schedule stopped, nothing sent unprompted.
//  * live: the 125 us slot timer converts the configured ADC inputs; every 10 ms frame is
//    processed by the main loop and sent as FRAME (board's 100 Hz).
//  * HIL real-time: the same timer and slot code, each conversion slot taking its code from the
//    FIFO of SAMPLES blocks instead of the ADC. The schedule starts once kRealtimePrefill blocks
//    are queued (so the host's first blocks do not race the first slot), or when fewer are
//    queued and no block came for kRealtimePrefillTimeoutUs (a short run); a frame that begins
//    with the FIFO empty is sent with kFrameUnderrun and counted, never hidden.
//  * HIL lockstep: each SAMPLES block is processed at once and answered with its FRAME.
// Configuration: SET_CONFIG parts are staged in an image buffer (which starts as the image of
// the configuration in effect), COMMIT_CONFIG applies it if its CRC is the host's and the check
// passes, so a configuration is never half applied. SET_CONFIG, COMMIT_CONFIG and SAVE_CONFIG are
// refused (NAK kNakWrongMode) while the slot timer runs (live, real-time): the schedule reads the
// channel map, and an EEPROM write (up to 0.4 s) would cost frames.
#ifndef HC_FIRMWARE_APP_BOARD_APP_HPP
#define HC_FIRMWARE_APP_BOARD_APP_HPP

#include <stdint.h>

#include "firmware/app/config_store.hpp"
#include "firmware/app/slot_engine.hpp"
#include "firmware/core/protocol.hpp"

namespace hc {
namespace fw {

static const uint8_t kRealtimePrefill = 4;  // blocks queued before the real-time schedule starts
// ... or fewer, once no block has come for this long (a run shorter than the prefill).
static const uint32_t kRealtimePrefillTimeoutUs = 20000;

struct Hal {
  // Queue a whole wire frame for transmission; false if it did not fit (dropped, not blocking).
  bool (*send)(const uint8_t* data, uint16_t n);
  uint32_t (*cycles)();  // CPU cycle counter, modulo 2^32
  uint32_t (*micros)();  // board time, us, modulo 2^32
  uint32_t (*millis)();  // uptime, ms
  // Slot timer: start (source SlotEngine::kSourceAdc or kSourceFifo) / stop / running.
  void (*schedule_start)(uint8_t source, const proto::DeviceConfig& cfg, BlockFifo* fifo);
  void (*schedule_stop)();
  // The latest closed frame from the slot engine, if any (atomic w.r.t. the slot ISR).
  bool (*take_frame)(FrameInputs* out);
  uint16_t (*tx_drops)();  // transmit-ring drops so far (the UART driver's counter)
  uint16_t (
      *rx_overruns)();      // received bytes lost so far: ring full or hardware overrun (mod 2^16)
  uint16_t probe_overhead;  // cycles of an empty cycles() pair, subtracted from measurements
  uint8_t reset_flags;      // MCUSR at boot (HELLO_RESP)
};

class BoardApp {
 public:
  BoardApp(const Hal& hal, ConfigStore* store);

  // Loads the configuration from EEPROM (defaults if none is valid) and enters boot_mode.
  void begin();
  // One received byte.
  void on_byte(uint8_t b);
  // Main-loop work: a closed frame is processed and sent; real-time start after prefill.
  void poll();

  uint8_t mode() const { return mode_; }
  uint8_t eeprom_status() const { return eeprom_status_; }
  const proto::DeviceConfig& config() const { return cfg_; }
  const proto::RxCounters& rx_counters() const { return rx_.counters(); }
  uint32_t max_cycles() const { return max_cycles_; }
  uint32_t frames_sent() const { return frames_sent_; }
  uint16_t fifo_level_codes() const {
    return static_cast<uint16_t>(fifo_.level() * kConversionsPerFrame);
  }

 private:
  void handle();
  void set_mode(uint8_t mode, bool reset);
  void send_frame(const FrameInputs& in, uint32_t heading, uint8_t extra_flags);
  void send_ack();
  void send_nak(uint8_t type, uint16_t seq, uint8_t reason, uint8_t detail);
  void send_config(uint8_t result, uint8_t first_bad);
  void on_set_config();
  void on_commit_config();
  void send_hello(uint32_t nonce);
  void send_status(uint8_t part);
  bool emit(uint16_t n);
  void on_samples();
  void reset_counters();
  void check_rx_overruns();
  // Heading for Eq. 19 of a frame whose host heading is `host` (from_block: this frame's block
  // carried it); flags kFrameHeadingIgnored and counts when the fixed heading overrides it.
  uint32_t frame_heading(uint32_t host, bool from_block, uint8_t* flags);

  Hal hal_;
  ConfigStore* store_;
  proto::Decoder rx_;
  proto::DeviceConfig cfg_;
  uint8_t staged_[proto::kDeviceConfigLen];  // SET_CONFIG parts, until COMMIT_CONFIG
  uint8_t staged_parts_;                     // bit i: part i staged since the last commit
  uint16_t active_crc_;                      // crc16 of cfg_'s image (CONFIG_RESULT)
  BlockFifo fifo_;
  proto::SeqGapCounter<uint32_t> block_gaps_;
  uint8_t tx_[proto::kMaxWireFrame];
  uint16_t tx_seq_;
  uint8_t mode_;
  uint8_t eeprom_status_;
  // The configuration in use is the built-in default (no valid EEPROM image and no SET_CONFIG
  // since): FRAME's kFrameDefaults. HELLO/STATUS report the EEPROM's own status regardless.
  bool on_defaults_;
  bool waiting_prefill_;
  uint16_t tx_drops_seen_;
  uint32_t last_block_us_;  // arrival of the last SAMPLES block (real-time prefill timeout)
  uint32_t heading_host_;   // last SAMPLES / HEADING heading (kHeadingFromHost)
  uint32_t frames_sent_;
  uint32_t blocks_received_;
  uint32_t max_cycles_;
  uint32_t fifo_underruns_;
  uint32_t fifo_overflows_;
  uint32_t rx_rejected_seen_;     // unknown-type + bad-length drops already answered by NAK
  uint16_t rx_overruns_seen_;     // the driver's counter when last looked at
  uint32_t rx_overruns_;          // since the counters were reset
  bool rx_overrun_pending_;       // for the next FRAME's kFrameRxOverrun
  bool heading_ignored_pending_;  // live: a HEADING differed from the fixed heading
  uint32_t heading_ignored_;
};

}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_APP_BOARD_APP_HPP
