#include "firmware/avr/uart0.hpp"

#include <avr/interrupt.h>
#include <avr/io.h>

namespace hc {
namespace fw {
namespace hw {

namespace {
// Rings of 256 bytes indexed by uint8: head written by the producer only, tail by the consumer
// only, and a one-byte index is read and written atomically on the AVR.
uint8_t g_rx[kUartRxSize];
volatile uint8_t g_rx_head = 0;
volatile uint8_t g_rx_tail = 0;
uint8_t g_tx[kUartTxSize];
volatile uint8_t g_tx_head = 0;
volatile uint8_t g_tx_tail = 0;
volatile UartCounters g_counters = {0, 0, 0, 0};
volatile bool g_tx_started = false;  // TXC0 is 0 until the first byte has gone out
}  // namespace

void uart0_init() {
  UCSR0B = 0;
  UCSR0A = _BV(U2X0);
  UBRR0H = 0;
  UBRR0L = static_cast<uint8_t>(F_CPU / (8UL * kUartBaud) - 1UL);
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

bool uart0_read(uint8_t* b) {
  const uint8_t tail = g_rx_tail;
  if (tail == g_rx_head) return false;
  *b = g_rx[tail];
  g_rx_tail = static_cast<uint8_t>(tail + 1u);
  return true;
}

uint8_t uart0_rx_level() {
  return static_cast<uint8_t>(g_rx_head - g_rx_tail);
}

uint16_t uart0_tx_free() {
  return static_cast<uint16_t>(kUartTxSize - 1u - static_cast<uint8_t>(g_tx_head - g_tx_tail));
}

bool uart0_write(const uint8_t* data, uint16_t n) {
  if (n > uart0_tx_free()) {
    const uint8_t sreg = SREG;
    cli();
    g_counters.tx_dropped = static_cast<uint16_t>(g_counters.tx_dropped + 1u);
    SREG = sreg;
    return false;
  }
  uint8_t head = g_tx_head;
  for (uint16_t i = 0; i < n; ++i) {
    g_tx[head] = data[i];
    head = static_cast<uint8_t>(head + 1u);
  }
  g_tx_head = head;
  g_tx_started = true;
  UCSR0B |= _BV(UDRIE0);
  return true;
}

bool uart0_tx_idle() {
  return g_tx_head == g_tx_tail && !(UCSR0B & _BV(UDRIE0)) &&
         (!g_tx_started || (UCSR0A & _BV(TXC0)));
}

UartCounters uart0_counters() {
  const uint8_t sreg = SREG;
  cli();
  UartCounters c;
  c.rx_overflow = g_counters.rx_overflow;
  c.rx_frame_err = g_counters.rx_frame_err;
  c.rx_hw_overrun = g_counters.rx_hw_overrun;
  c.tx_dropped = g_counters.tx_dropped;
  SREG = sreg;
  return c;
}

}  // namespace hw
}  // namespace fw
}  // namespace hc

using namespace hc::fw::hw;

ISR(USART0_RX_vect) {
  const uint8_t status = UCSR0A;  // read before UDR0: the flags belong to the byte in UDR0
  const uint8_t b = UDR0;
  if (status & _BV(FE0)) {
    g_counters.rx_frame_err = static_cast<uint16_t>(g_counters.rx_frame_err + 1u);
    return;
  }
  if (status & _BV(DOR0)) {
    g_counters.rx_hw_overrun = static_cast<uint16_t>(g_counters.rx_hw_overrun + 1u);
  }
  const uint8_t head = g_rx_head;
  const uint8_t next = static_cast<uint8_t>(head + 1u);
  if (next == g_rx_tail) {
    g_counters.rx_overflow = static_cast<uint16_t>(g_counters.rx_overflow + 1u);
    return;
  }
  g_rx[head] = b;
  g_rx_head = next;
}

ISR(USART0_UDRE_vect) {
  const uint8_t tail = g_tx_tail;
  if (tail == g_tx_head) {
    UCSR0B &= static_cast<uint8_t>(~_BV(UDRIE0));
    return;
  }
  UCSR0A = static_cast<uint8_t>((UCSR0A & _BV(U2X0)) | _BV(TXC0));  // clear TXC0, keep U2X0
  UDR0 = g_tx[tail];
  g_tx_tail = static_cast<uint8_t>(tail + 1u);
}
