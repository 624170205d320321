// HyperCube LPS firmware for the Arduino Mega 2560: binds the application (firmware/app/
// board_app.hpp: protocol, modes, frame assembly) to the drivers (firmware/avr/: UART0, Timer1
// slot schedule and ADC, Timer3 cycle counter, EEPROM, watchdog) and runs the main loop.
// docs/firmware.md has the build, flash, modes, memory map and timing.
#include <avr/interrupt.h>
#include <avr/io.h>

#include "firmware/app/board_app.hpp"
#include "firmware/avr/cycle_counter.hpp"
#include "firmware/avr/eeprom_io.hpp"
#include "firmware/avr/slot_timer.hpp"
#include "firmware/avr/uart0.hpp"
#include "firmware/avr/watchdog.hpp"

namespace {

using namespace hc::fw;

bool hal_send(const uint8_t* data, uint16_t n) {
  return hw::uart0_write(data, n);
}

bool hal_take_frame(FrameInputs* out) {
  const uint8_t sreg = SREG;
  cli();
  const bool got = hw::slot_engine().take_frame(out);
  SREG = sreg;
  return got;
}

uint16_t hal_tx_drops() {
  return hw::uart0_counters().tx_dropped;
}

uint16_t hal_rx_overruns() {
  const hw::UartCounters c = hw::uart0_counters();
  return static_cast<uint16_t>(c.rx_overflow + c.rx_hw_overrun);
}

// The lockstep window (proto::lockstep_window) is derived from these ring sizes.
static_assert(hw::kUartRxSize == hc::proto::kBoardRxRing, "receive ring size");
static_assert(hw::kUartTxSize == hc::proto::kBoardTxRing, "transmit ring size");

// Bytes handled per main-loop pass before a waiting frame is served: a full receive ring (256)
// takes ~0.5 ms to parse, well inside a frame period.
const uint16_t kBytesPerPass = 64;

}  // namespace

int main() {
  hw::cycle_counter_init();
  hw::uart0_init();
  hw::slot_timer_init();
  sei();
  // The probe overhead is measured with interrupts on its own (cycle_counter_init, before sei).
  Hal hal;
  hal.send = hal_send;
  hal.cycles = hw::cycles_now;
  hal.micros = hw::micros_now;
  hal.millis = hw::millis_now;
  hal.schedule_start = hw::slot_timer_start;
  hal.schedule_stop = hw::slot_timer_stop;
  hal.take_frame = hal_take_frame;
  hal.tx_drops = hal_tx_drops;
  hal.rx_overruns = hal_rx_overruns;
  hal.probe_overhead = hw::cycles_probe_overhead();
  hal.reset_flags = hw::reset_cause();

  static ConfigStore store(hw::eeprom_read, hw::eeprom_write);
  static BoardApp app(hal, &store);
  hw::watchdog_start();
  app.begin();
  for (;;) {
    hw::watchdog_kick();
    uint8_t b;
    for (uint16_t i = 0; i < kBytesPerPass && hw::uart0_read(&b); ++i) app.on_byte(b);
    app.poll();
  }
}
