// Watchdog (ATmega2560 §12.4): system reset when the main loop stops calling watchdog_kick() for
// 250 ms (25 frame periods: a stalled loop, a wedged parser, a runaway ISR). The reset cause is
// read from MCUSR at start-up, before anything clears it, and reported in the hello/status
// message. Note: the Mega's stk500v2 bootloader of old boards does not clear WDRF/disable the
// watchdog and loops on a watchdog reset; current Mega bootloaders do (`docs/firmware.md`).
#ifndef HC_FIRMWARE_AVR_WATCHDOG_HPP
#define HC_FIRMWARE_AVR_WATCHDOG_HPP

#include <stdint.h>

namespace hc {
namespace fw {
namespace hw {

static const uint8_t kResetPowerOn = 0x01;   // PORF
static const uint8_t kResetExternal = 0x02;  // EXTRF (reset pin, DTR of the USB serial)
static const uint8_t kResetBrownOut = 0x04;  // BORF
static const uint8_t kResetWatchdog = 0x08;  // WDRF
static const uint8_t kResetJtag = 0x10;      // JTRF

// The MCUSR bits saved by the .init3 hook (then cleared and the watchdog disabled, so a reset
// that came from the watchdog cannot loop).
uint8_t reset_cause();
void watchdog_start();  // 250 ms
void watchdog_kick();
// Deliberate reset (the RESET command): a 15 ms watchdog timeout with interrupts off.
void watchdog_reboot() __attribute__((noreturn));

}  // namespace hw
}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_AVR_WATCHDOG_HPP
