// Cycle counter at the CPU clock and the board's microsecond timestamp (ATmega2560, 16 MHz).
// Timer/Counter3 runs free at clk/1 (prescaler 1, normal mode); its overflow interrupt extends
// the 16-bit count by a 32-bit software word, so the counter is 48 bits wide (wraps after
// 2^48 / 16 MHz = 203 days). now() returns the low 32 bits (wraps every 268 s: differences of
// two readings less than that apart are exact in uint32 arithmetic); micros() is the count / 16,
// uint32, wrapping after 2^32 us = 71.6 min, exact (no drift: it is the same crystal count).
// Timer3 is reserved for this: nothing else may reconfigure it.
#ifndef HC_FIRMWARE_AVR_CYCLE_COUNTER_HPP
#define HC_FIRMWARE_AVR_CYCLE_COUNTER_HPP

#include <avr/io.h>
#include <stdint.h>

namespace hc {
namespace fw {
namespace hw {

// Starts Timer3 (call once, interrupts may be off).
void cycle_counter_init();
// CPU cycles since cycle_counter_init(), modulo 2^32. Safe from ISRs and the main loop
// (briefly disables interrupts: 4 cycles of jitter added to other ISRs at most ~20 cycles).
uint32_t cycles_now();
// Microseconds since cycle_counter_init(), modulo 2^32.
uint32_t micros_now();
// Milliseconds since cycle_counter_init() (a 48-bit division: for status reports, not hot paths).
uint32_t millis_now();
// The cost of one cycles_now() call pair as seen by its caller, measured at start-up (the probe
// overhead a measurement subtracts): t1 - t0 for back-to-back calls with interrupts off.
uint16_t cycles_probe_overhead();

// Timer3 overflows so far (bits 16..47 of the count); written by the overflow ISR only.
extern volatile uint32_t g_cycle_overflows;

// micros_now() for interrupt handlers (interrupts already off): inline, so the calling ISR
// makes no call and saves no more registers than it uses.
inline uint32_t micros_in_isr() {
  uint16_t t = TCNT3;
  uint32_t h = g_cycle_overflows;
  if (TIFR3 & _BV(TOV3)) {  // an overflow whose ISR has not run yet
    t = TCNT3;
    ++h;
  }
  return (h << 12) | static_cast<uint32_t>(t >> 4);
}

}  // namespace hw
}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_AVR_CYCLE_COUNTER_HPP
