#include "firmware/avr/cycle_counter.hpp"

#include <avr/interrupt.h>
#include <avr/io.h>

namespace hc {
namespace fw {
namespace hw {

volatile uint32_t g_cycle_overflows = 0;

namespace {
uint16_t g_probe_overhead = 0;

// Both halves read with interrupts off. An overflow whose ISR has not run yet shows as TOV3
// set: then the low word is read again (it is now certainly past that overflow) and the
// overflow counted. Exact as long as interrupts are never off for 65536 cycles (4 ms).
inline void read_count(uint32_t* hi, uint16_t* lo) {
  const uint8_t sreg = SREG;
  cli();
  uint16_t t = TCNT3;
  uint32_t h = g_cycle_overflows;
  if (TIFR3 & _BV(TOV3)) {
    t = TCNT3;
    ++h;
  }
  SREG = sreg;
  *hi = h;
  *lo = t;
}
}  // namespace

void cycle_counter_init() {
  TCCR3A = 0;
  TCCR3B = 0;
  TCNT3 = 0;
  g_cycle_overflows = 0;
  TIFR3 = _BV(TOV3);
  TIMSK3 = _BV(TOIE3);
  TCCR3B = _BV(CS30);  // clk/1
  const uint8_t sreg = SREG;
  cli();
  const uint32_t t0 = cycles_now();
  const uint32_t t1 = cycles_now();
  SREG = sreg;
  g_probe_overhead = static_cast<uint16_t>(t1 - t0);
}

uint32_t cycles_now() {
  uint32_t hi;
  uint16_t lo;
  read_count(&hi, &lo);
  return (hi << 16) | lo;
}

uint32_t micros_now() {
  uint32_t hi;
  uint16_t lo;
  read_count(&hi, &lo);
  // (hi * 2^16 + lo) / 16 modulo 2^32 = hi * 2^12 + lo / 16, hi taken modulo 2^20.
  return (hi << 12) | static_cast<uint32_t>(lo >> 4);
}

uint32_t millis_now() {
  uint32_t hi;
  uint16_t lo;
  read_count(&hi, &lo);
  const uint64_t count = (static_cast<uint64_t>(hi) << 16) | lo;
  return static_cast<uint32_t>(count / (F_CPU / 1000UL));
}

uint16_t cycles_probe_overhead() {
  return g_probe_overhead;
}

}  // namespace hw
}  // namespace fw
}  // namespace hc

ISR(TIMER3_OVF_vect) {
  hc::fw::hw::g_cycle_overflows = hc::fw::hw::g_cycle_overflows + 1;
}
