#include "firmware/avr/watchdog.hpp"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>

// In .noinit: the C start-up code must not zero it after .init3 has stored it.
static uint8_t g_mcusr __attribute__((section(".noinit")));

// Runs before the C runtime's data/bss initialisation (avr-libc .init3): the watchdog stays
// enabled across a watchdog reset at its shortest timeout, so it must be stopped here.
extern "C" void hc_fw_early_init() __attribute__((naked, used, section(".init3")));
extern "C" void hc_fw_early_init() {
  g_mcusr = MCUSR;
  MCUSR = 0;
  wdt_disable();
}

namespace hc {
namespace fw {
namespace hw {

uint8_t reset_cause() {
  return static_cast<uint8_t>(g_mcusr & 0x1Fu);
}

void watchdog_start() {
  wdt_enable(WDTO_250MS);
}

void watchdog_kick() {
  wdt_reset();
}

void watchdog_reboot() {
  cli();
  wdt_enable(WDTO_15MS);
  for (;;) {
  }
}

}  // namespace hw
}  // namespace fw
}  // namespace hc
