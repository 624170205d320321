// A program for another AVR than the Mega's (built with -mmcu=atmega328p, the Uno's MCU), for the
// virtual board's refusal of a firmware ELF made for the wrong MCU (hil/vboard.cpp, check_elf).
// With HC_SIGNATURE it carries avr-libc's .signature section (1E 95 0F); without it only the
// architecture avr-gcc writes into the ELF header (avr5) tells the MCU.
#include <avr/io.h>
#ifdef HC_SIGNATURE
#include <avr/signature.h>
#endif

int main(void) {
  DDRB = 0x20;  // the Uno's LED pin (PB5)
  for (;;) PORTB ^= 0x20;
}
