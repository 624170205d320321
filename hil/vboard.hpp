// VBoard: the virtual board, an ATmega2560 at 16 MHz emulated by libsimavr, running the same
// ELF that is flashed on a Mega (CI's stand-in for the real board; docs/hil.md).
//
// * UART0 is bridged to a pseudo-terminal of its own (openpty: /dev/pts/N, unique per instance,
//   so parallel tests never collide; optionally a symlink to it at a path of the caller's
//   choosing). Clients open it like a serial port (PtyTransport, avrdude, picocom).
// * Host -> board bytes are fed only while simavr's 64-byte UART RX FIFO has room (its XOFF /
//   XON irqs); what the pty cannot hand over waits in the kernel's pty buffer, so no byte is ever
//   dropped on the way in. Board -> host bytes are written to the pty while a client has it
//   open, and counted as dropped while nobody does (as on a real board with the port closed).
// * simavr paces UART bytes at 11 bit times per byte (it counts a parity bit even for 8N1) from
//   the baud rate the firmware set; uart_baud() reports that rate (F_CPU / (8 or 16) / (UBRR+1)).
// * ADC: millivolts on channels 0..15, either now (set_adc_mv, applied at the next 1 ms chunk
//   boundary of the emulation thread) or from a schedule in emulated cycles (applied by a simavr
//   cycle timer at the first instruction boundary at or after the event's cycle: exact and
//   independent of host speed). Channels 0..7 go through simavr's ADC (ADC_IRQ_ADC0 + n);
//   simavr 1.6 does not model ADC8..15 (its adc_values[] has 8 entries), so for those the board
//   wraps simavr's ADCL/ADCH read handlers and converts with the same transfer
//   (simavr_adc_code). vcc, avcc and aref are set (5000 mV by default); simavr's ADC reads 0
//   without them.
// * ADC trace (set_adc_trace): every conversion result the firmware reads (each ADCL read), as
//   {cycle, input, millivolts in effect, code}, for the host to drain (drain_adc_trace).
// * Digital inputs: a Mega pin (2..69, the board's numbering: mega_pin) driven high or low now
//   (set_pin) or from a schedule in emulated cycles (schedule_pins), through simavr's I/O port
//   pin irqs (the PINx bit the firmware reads while the pin is an input).
// * Trigger-relative schedules (schedule_at_trigger): ADC and pin events whose cycles count from
//   the first write of a chosen I/O register with chosen bits set, e.g. Timer1's clock select
//   (kTimer1StartTrigger): the analog mode's injection then sits on the firmware's own slot
//   grid however late the host's SET_MODE reached the board; and a hold at a cycle after the
//   trigger (hold_after_trigger), so host messages meet emulated deadlines.
// * Speed: free-running (as fast as the host allows; the firmware's sleep is fast-forwarded to
//   the next timer event) or throttled to real time (emulated time never runs ahead of the wall
//   clock by more than 1 ms).
// * Optionally Debian's stk500v2 Mega bootloader is loaded at 0x3E000 and the reset vector set
//   to it (BOOTRST), so the real avrdude command flashes the virtual board; with reset_on_open
//   the board resets each time a client opens the pty, like a Mega's DTR auto-reset.
// * EEPROM: erased (0xFF) at start unless eeprom_file names a file, which then holds the 4 KiB
//   EEPROM across runs like a real board's: loaded at construction if it exists, written
//   (atomically) when the emulation stops. A reset() keeps the EEPROM, as on the chip.
//
// All simavr calls happen on the emulation thread; the public methods are thread-safe.
#ifndef HC_HIL_VBOARD_HPP
#define HC_HIL_VBOARD_HPP

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "firmware/core/mega_pins.hpp"

namespace hc::hil {

class VBoardError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One ADC input change: from emulated cycle `cycle` on, channel `channel` reads `millivolts`.
struct AdcEvent {
  uint64_t cycle = 0;
  uint8_t channel = 0;
  uint32_t millivolts = 0;
};

// One ADC result the firmware read: at emulated cycle `cycle` (the ADCL read), single-ended input
// `input` (0..15; kAdcReadNotSingleEnded for differential, gain or internal inputs), the
// millivolts that input had then, the reference in use and the 10-bit code returned.
struct AdcRead {
  uint64_t cycle = 0;
  uint8_t input = 0;
  uint32_t millivolts = 0;
  uint32_t vref_mv = 0;
  uint16_t code = 0;
};
inline constexpr uint8_t kAdcReadNotSingleEnded = 0xFF;

// One digital input change: from emulated cycle `cycle` on, Mega pin `pin` is at `high`.
struct PinEvent {
  uint64_t cycle = 0;
  uint8_t pin = 0;
  bool high = false;
};

// A Mega 2560 pin (0..69, A0..A15 = 54..69) on the ATmega2560: port letter 'A'..'L' (no 'I')
// and bit, from the board's schematic (the same map as firmware/avr/slot_timer.cpp): pin 2 =
// PE4, 3 = PE5, 13 = PB7, 54 = PF0, 69 = PK7. Throws VBoardError for pin > 69.
struct MegaPin {
  char port = 'A';
  uint8_t bit = 0;
};
MegaPin mega_pin(uint8_t pin);

// "Cycle 0" of a trigger-relative schedule: the first write of data-space address `data_addr`
// whose value has a bit of `mask` set, after the schedule took effect.
struct ScheduleTrigger {
  uint16_t data_addr = 0;
  uint8_t mask = 0;
};
// TCCR1B (0x81) written with a clock select CS12:0 != 0: Timer1 starts. The project firmware
// does this once per SET_MODE live / real time (slot_timer_start, TCNT1 = 0 just before).
inline constexpr ScheduleTrigger kTimer1StartTrigger{0x81, 0x07};

// The same event at an emulated time in seconds (rounded to the nearest cycle).
AdcEvent adc_event_at_time(double seconds, uint8_t channel, uint32_t millivolts,
                           uint32_t frequency_hz = 16000000);

// simavr 1.6's ADC transfer (avr_adc.c, avr_adc_read_l): code = min(1023, mV * 1023 / Vref)
// in unsigned integer arithmetic (truncating), the millivolts latched when the firmware reads
// ADCL. The real ATmega2560 (and dsp/adc.hpp's ideal model) is code = floor(V * 1024 / Vref):
// for the same whole millivolts simavr's code is the same or 1 lower (docs/hil.md).
inline uint16_t simavr_adc_code(uint32_t millivolts, uint32_t vref_mv) {
  const uint64_t c = static_cast<uint64_t>(millivolts) * 1023u / vref_mv;
  return static_cast<uint16_t>(c > 1023u ? 1023u : c);
}
// The smallest whole millivolts that simavr converts to `code` (0..1023): inject this to make
// the emulated ADC return a chosen code exactly (1 mV is 0.2 LSB at Vref = 5 V, so every code
// is reachable).
inline uint32_t simavr_mv_for_code(uint16_t code, uint32_t vref_mv) {
  return static_cast<uint32_t>((static_cast<uint64_t>(code) * vref_mv + 1022u) / 1023u);
}

// Where Debian's arduino-core-avr puts the Mega's stk500v2 bootloader ("" if not installed).
std::string default_bootloader_hex();

struct VBoardConfig {
  std::string elf;             // firmware ELF; may be empty when a bootloader is loaded
  std::string bootloader_hex;  // Intel HEX of the bootloader ("" = none)
  bool realtime = false;       // throttle to real time (else free-running)
  uint32_t frequency_hz = 16000000;
  uint32_t vcc_mv = 5000, avcc_mv = 5000, aref_mv = 5000;
  bool wait_for_client = false;  // hold the emulation at cycle 0 until a client opens the pty
  bool reset_on_open = false;    // reset the AVR whenever a client opens the pty (DTR reset)
  std::string link_path;         // optional symlink to the pty (replaced if it is a symlink)
  std::vector<AdcEvent> adc_schedule;
  uint64_t max_cycles = 0;  // stop the emulation at this cycle (0 = run until stop())
  std::string eeprom_file;  // the EEPROM kept in this file across runs ("" = erased at start)
};

struct VBoardStats {
  uint64_t cycles = 0;
  uint64_t bytes_to_board = 0;           // fed into the UART
  uint64_t bytes_from_board = 0;         // written by the firmware to UDR0
  uint64_t bytes_dropped_no_client = 0;  // firmware output while no client had the pty open
  uint64_t resets = 0;                   // resets after power-up (reset_on_open, reset())
  uint64_t adc_events_applied = 0;
  uint32_t uart_baud = 0;
  std::string cpu_state;  // "running", "sleeping", "stopped", "done", "crashed", "not started"
};

class VBoard {
 public:
  // Loads the ELF (and bootloader) and creates the pty; throws VBoardError naming the file and
  // the problem (missing, not an ELF, not an AVR ELF, bad HEX, ...).
  explicit VBoard(VBoardConfig config);
  ~VBoard();  // stops the emulation, closes the pty, removes the symlink
  VBoard(const VBoard&) = delete;
  VBoard& operator=(const VBoard&) = delete;

  void start();  // starts the emulation thread (once)
  void stop();   // stops it and waits for it; idempotent
  bool running() const { return running_.load(); }

  const std::string& pty_path() const { return pty_path_; }  // /dev/pts/N
  // The path clients should open: the symlink if one was asked for, else the pty.
  std::string port_path() const {
    return config_.link_path.empty() ? pty_path_ : config_.link_path;
  }

  void set_adc_mv(uint8_t channel, uint32_t millivolts);   // throws VBoardError for channel > 7
  void schedule_adc(const std::vector<AdcEvent>& events);  // adds to the schedule
  // The ADC trace: off by default; while on, every ADCL read is recorded (up to kAdcTraceCap
  // reads waiting; beyond that they are counted in adc_trace_dropped()). drain returns the
  // reads recorded so far, in order, and empties the buffer.
  static constexpr size_t kAdcTraceCap = size_t{1} << 21;
  void set_adc_trace(bool on) { trace_on_.store(on); }
  bool adc_trace() const { return trace_on_.load(); }
  std::vector<AdcRead> drain_adc_trace();
  uint64_t adc_trace_dropped() const { return trace_dropped_.load(); }

  // Digital inputs, pins 2..69 (0 and 1 are UART0: refused with VBoardError). set_pin applies at
  // the next 1 ms chunk boundary, schedule_pins at the events' cycles (like the ADC).
  void set_pin(uint8_t pin, bool high);
  void schedule_pins(const std::vector<PinEvent>& events);
  // The level at pin `pin` (0..69) as of the last 1 ms chunk boundary: the external level the
  // board drives (the PINx register's raw bit; the firmware sees it while the pin is an input).
  bool pin_level(uint8_t pin) const;

  // ADC and pin events with cycles counted from the trigger (see ScheduleTrigger), armed at the
  // next chunk boundary (so before any byte written to the pty after this call reaches the
  // firmware). A later call replaces a trigger that has not fired yet.
  void schedule_at_trigger(const ScheduleTrigger& trigger, const std::vector<AdcEvent>& adc,
                           const std::vector<PinEvent>& pins);
  // The cycle at which the last armed trigger fired, if it did.
  std::optional<uint64_t> trigger_cycle() const {
    const int64_t c = trigger_cycle_.load();
    return c < 0 ? std::nullopt : std::optional<uint64_t>(static_cast<uint64_t>(c));
  }
  // Holds the emulation at (the armed trigger's cycle + offset) until the hold is moved on or
  // released; no effect before the trigger fired. The pty is still served while held: host
  // bytes reach the UART FIFO (64 bytes) and the board's output the client. So a host message
  // written before the hold is moved past a deadline reaches the firmware by that deadline in
  // emulated time (at most one 1 ms chunk after the old hold), however slow the host is (the
  // analog mode's HEADING messages).
  void hold_after_trigger(uint64_t offset) { hold_offset_.store(static_cast<int64_t>(offset)); }
  void release_hold() { hold_offset_.store(-1); }
  bool held() const { return held_.load(); }
  uint64_t hold_count() const { return holds_.load(); }  // chunks that waited at a hold

  const VBoardConfig& config() const { return config_; }

  void set_realtime(bool on) { realtime_.store(on); }
  bool realtime() const { return realtime_.load(); }
  void set_reset_on_open(bool on) { reset_on_open_.store(on); }
  void reset();  // resets the AVR (the reset button) at the next instruction boundary
  // The EEPROM's bytes (4096) now: a copy taken on the calling thread (a byte being written at
  // that instant may be old or new, as a power cut would leave it).
  std::vector<uint8_t> eeprom() const;
  // EEPROM byte writes the firmware started since power-up (every EEPE strobe).
  uint64_t eeprom_writes() const { return eeprom_writes_.load(); }
  // A power cut in the middle of an EEPROM save, exact to the instruction: the AVR resets right
  // after the instruction that makes eeprom_writes() reach n (once; 0 = off). simavr completes
  // each byte write at once, so a whole save takes microseconds and no wall-clock reset() can
  // land inside it.
  void reset_at_eeprom_write(uint64_t n) { eeprom_cut_at_.store(n); }

  uint64_t cycles() const { return cycles_.load(); }
  double emulated_seconds() const { return static_cast<double>(cycles()) / config_.frequency_hz; }
  uint32_t uart_baud() const { return baud_.load(); }
  uint32_t frequency_hz() const { return config_.frequency_hz; }
  VBoardStats stats() const;
  // Why the emulation stopped by itself ("" while running or after stop()).
  std::string failure() const;
  // Waits until the emulated clock reached `cycle` (true) or the wall-clock timeout passed or
  // the emulation ended (false).
  bool wait_for_cycle(uint64_t cycle, std::chrono::milliseconds timeout) const;

  // simavr's log messages at or below this level are printed on stderr (process-wide; default
  // 2 = errors). 0 silences simavr, 4 traces.
  static void set_simavr_log_level(int level);

 private:
  struct Sim;  // the simavr side (avr_t, irqs, buffers): touched by the emulation thread only
  void run();

  VBoardConfig config_;
  std::unique_ptr<Sim> sim_;
  std::string pty_path_;
  int master_fd_ = -1;
  std::thread thread_;
  std::atomic<bool> running_{false}, stop_{false}, started_{false};
  std::atomic<bool> realtime_{false}, reset_on_open_{false}, reset_request_{false};
  std::atomic<uint64_t> cycles_{0}, bytes_to_board_{0}, bytes_from_board_{0}, dropped_{0},
      resets_{0}, adc_applied_{0}, eeprom_writes_{0}, eeprom_cut_at_{0};
  std::atomic<uint32_t> baud_{0};
  std::atomic<int> cpu_state_{-1};
  mutable std::mutex mu_;  // guards the pending ADC and pin changes, the trigger and failure_
  std::vector<AdcEvent> pending_now_, pending_schedule_;
  std::vector<PinEvent> pending_pins_now_, pending_pins_;
  struct PendingTrigger {
    ScheduleTrigger trigger;
    std::vector<AdcEvent> adc;
    std::vector<PinEvent> pins;
  };
  std::optional<PendingTrigger> pending_trigger_;
  std::string failure_;
  std::atomic<bool> trace_on_{false};
  std::atomic<uint64_t> trace_dropped_{0};
  std::atomic<int64_t> trigger_cycle_{-1};
  std::atomic<int64_t> hold_offset_{-1};
  std::atomic<bool> held_{false};
  std::atomic<uint64_t> holds_{0};
  std::atomic<uint8_t> pin_regs_[mega::kPorts] =
      {};  // raw PINA..PINL (no I) at the last chunk boundary
  std::mutex trace_mu_;
  std::vector<AdcRead> trace_;
};

}  // namespace hc::hil

#endif  // HC_HIL_VBOARD_HPP
