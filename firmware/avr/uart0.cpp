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
  // n < 256 here (the ring's free space): the copy in at most two pointer runs with a byte
  // counter, up to the ring's end and from its start (7 cycles a byte; indexing the ring byte by
  // byte took 16, about 650 cycles a FRAME).
  const uint8_t head = g_tx_head;
  const uint8_t total = static_cast<uint8_t>(n);
  const uint16_t room = static_cast<uint16_t>(kUartTxSize - head);  // up to the ring's end
  uint8_t first = n < room ? total : static_cast<uint8_t>(room);
  uint8_t rest = static_cast<uint8_t>(total - first);
  uint8_t* dst = g_tx + head;
  while (first != 0) {
    *dst++ = *data++;
    --first;
  }
  dst = g_tx;
  while (rest != 0) {
    *dst++ = *data++;
    --rest;
  }
  g_tx_head = static_cast<uint8_t>(head + total);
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

// Transmit: one byte from the ring into UDR0 per data-register-empty interrupt (7 400 a second
// with FRAMEs at 100 Hz); an empty ring turns the interrupt off. TXC0 is cleared with the byte
// that empties the ring, right after it enters UDR0 (from then on TXC0 can only be set by that
// byte leaving, so uart0_tx_idle() sees the last byte leave even when a gap in a burst, the
// interrupt held off longer than a byte, had set it). In assembly, naked: it saves SREG and the
// three registers it uses (avr-gcc's prologue also saves r0, r1 and RAMPZ: 73 cycles with the
// entry; 53 here, 61 with TXC0 cleared on every byte). The ring is 256 bytes indexed by the
// uint8 tail, so tail + 1 wraps by itself, and the new tail is the low byte of the byte's
// address minus lo8(ring - 1), modulo 256.
ISR(USART0_UDRE_vect, ISR_NAKED) {
  __asm__ __volatile__(
      "push r24\n\t"
      "in r24, __SREG__\n\t"
      "push r24\n\t"
      "push r30\n\t"
      "push r31\n\t"
      "lds r30, %[tail]\n\t"
      "lds r24, %[head]\n\t"
      "cp r30, r24\n\t"
      "breq 1f\n\t"
      "ldi r31, 0\n\t"
      "subi r30, lo8(-(%[ring]))\n\t"
      "sbci r31, hi8(-(%[ring]))\n\t"
      "ld r24, Z\n\t"
      "sts %[udr], r24\n\t"
      "subi r30, lo8(%[ring] - 1)\n\t"  // tail + 1
      "sts %[tail], r30\n\t"
      "lds r24, %[head]\n\t"
      "cp r30, r24\n\t"
      "brne 2f\n\t"
      "lds r24, %[ucsra]\n\t"  // the ring's last byte: clear TXC0 (write 1), keep U2X0
      "andi r24, %[u2x]\n\t"
      "ori r24, %[txc]\n\t"
      "sts %[ucsra], r24\n\t"
      "rjmp 2f\n\t"
      "1:\n\t"
      "lds r24, %[ucsrb]\n\t"  // nothing to send: interrupt off
      "andi r24, %[nudrie]\n\t"
      "sts %[ucsrb], r24\n\t"
      "2:\n\t"
      "pop r31\n\t"
      "pop r30\n\t"
      "pop r24\n\t"
      "out __SREG__, r24\n\t"
      "pop r24\n\t"
      "reti" ::[tail] "i"(&g_tx_tail),
      [head] "i"(&g_tx_head), [ring] "i"(g_tx), [ucsra] "i"(_SFR_MEM_ADDR(UCSR0A)),
      [ucsrb] "i"(_SFR_MEM_ADDR(UCSR0B)), [udr] "i"(_SFR_MEM_ADDR(UDR0)), [u2x] "M"(_BV(U2X0)),
      [txc] "M"(_BV(TXC0)), [nudrie] "M"(0xFF & ~_BV(UDRIE0)));
}
