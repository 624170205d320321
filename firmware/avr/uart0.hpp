// UART0 (the Mega's USB serial, pins D0/D1) with interrupt-driven receive and transmit rings.
// 500000 baud, 8N1, double speed: UBRR0 = F_CPU / (8 * baud) - 1 = 3, exact at 16 MHz (0 %
// error). Registers written U2X0 first, then UBRR0H, then UBRR0L: simavr recomputes the baud
// only on the UBRR0L write.
//
// Receive: the RX-complete ISR moves each byte into a 256-byte ring (uint8 indices, so the ISR
// and the main loop share it without locks); a byte arriving on a full ring, a framing error and
// a hardware data overrun are each counted, the byte dropped. Transmit: write() queues a whole
// message or nothing: if the ring lacks room the message is dropped and counted (a frame is never
// half sent and the main loop never waits for the link); the data-register-empty ISR drains it.
#ifndef HC_FIRMWARE_AVR_UART0_HPP
#define HC_FIRMWARE_AVR_UART0_HPP

#include <stdint.h>

namespace hc {
namespace fw {
namespace hw {

static const uint32_t kUartBaud = 500000;
static const uint16_t kUartRxSize = 256;
static const uint16_t kUartTxSize = 256;

struct UartCounters {
  uint16_t rx_overflow;    // bytes dropped: receive ring full
  uint16_t rx_frame_err;   // bytes with a framing error (FE0)
  uint16_t rx_hw_overrun;  // hardware overruns (DOR0): bytes lost before the ISR ran
  uint16_t tx_dropped;     // messages dropped: transmit ring full
};

void uart0_init();
// Next received byte into *b: true, or false when the ring is empty.
bool uart0_read(uint8_t* b);
// Bytes waiting in the receive ring.
uint8_t uart0_rx_level();
// Queues n bytes (n <= kUartTxSize - 1) as one unit: true, or false (dropped and counted).
bool uart0_write(const uint8_t* data, uint16_t n);
// Free space in the transmit ring, bytes.
uint16_t uart0_tx_free();
// True once every queued byte has left the shift register.
bool uart0_tx_idle();
// A snapshot of the counters.
UartCounters uart0_counters();

}  // namespace hw
}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_AVR_UART0_HPP
