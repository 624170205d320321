// Test program for the virtual board (hil/vboard.hpp), independent of the real firmware.
//
// At reset it samples ADC channel 0 twenty times on Timer1 ticks (every 1 ms of emulated time,
// starting 1 ms after reset; prescaler 128, AVcc reference), so an ADC schedule synchronised to
// emulated cycles can be checked deterministically. Then it prints "ECHO\n" and serves UART0
// (117647 baud: U2X0, UBRR0 = 16) with interrupt-driven receive, sleeping in idle between bytes:
//   0xF0 | ch (ch 0..7)  -> 0xF0 | ch, code low byte, code high byte (a fresh conversion)
//   0xE0 | ch (ch 0..15) -> 0xE0 | ch, code low byte, code high byte (ADC8..15: MUX5 set)
//   0xF8                 -> 0xF8, then the 20 boot samples as (low, high) byte pairs
//   any other byte       -> echoed back
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>

#define BOOT_SAMPLES 20

static volatile uint8_t rx_buf[256];
static volatile uint8_t rx_head;
static uint8_t rx_tail;
static uint16_t boot_samples[BOOT_SAMPLES];

ISR(USART0_RX_vect) { rx_buf[rx_head++] = UDR0; }

static void tx(uint8_t b) {
  while (!(UCSR0A & _BV(UDRE0))) {
  }
  UDR0 = b;
}

static uint16_t adc_read(uint8_t ch) {
  ADMUX = (uint8_t)(_BV(REFS0) | (ch & 7u));
  ADCSRB = ch >= 8 ? _BV(MUX5) : 0;
  ADCSRA = _BV(ADEN) | _BV(ADSC) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
  while (ADCSRA & _BV(ADSC)) {
  }
  return ADC;
}

int main(void) {
  // Timer1 CTC at 1 kHz: 16 MHz / 8 / 2000.
  OCR1A = 1999;
  TCCR1B = _BV(WGM12) | _BV(CS11);
  for (uint8_t i = 0; i < BOOT_SAMPLES; ++i) {
    while (!(TIFR1 & _BV(OCF1A))) {
    }
    TIFR1 = _BV(OCF1A);
    boot_samples[i] = adc_read(0);
  }
  TCCR1B = 0;

  UCSR0A = _BV(U2X0);  // simavr recomputes the baud rate on the UBRR0L write: U2X0 first
  UBRR0H = 0;
  UBRR0L = 16;
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
  sei();
  tx('E');
  tx('C');
  tx('H');
  tx('O');
  tx('\n');

  SMCR = 0;  // idle sleep mode (set_sleep_mode() trips -Wconversion in avr-libc 2.0)
  for (;;) {
    cli();
    if (rx_head == rx_tail) {
      sleep_enable();
      sei();
      sleep_cpu();
      sleep_disable();
      continue;
    }
    sei();
    const uint8_t b = rx_buf[rx_tail++];
    if ((b & 0xF8u) == 0xF0u || (b & 0xF0u) == 0xE0u) {
      const uint16_t code = adc_read((b & 0xF0u) == 0xE0u ? (uint8_t)(b & 15u) : (uint8_t)(b & 7u));
      tx(b);
      tx((uint8_t)(code & 0xFFu));
      tx((uint8_t)(code >> 8));
    } else if (b == 0xF8u) {
      tx(b);
      for (uint8_t i = 0; i < BOOT_SAMPLES; ++i) {
        tx((uint8_t)(boot_samples[i] & 0xFFu));
        tx((uint8_t)(boot_samples[i] >> 8));
      }
    } else {
      tx(b);
    }
  }
}
