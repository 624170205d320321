// The Arduino Mega 2560's pins: its digital pin numbers on the ATmega2560's ports (the board's
// schematic), and its ADC inputs. One table for the firmware (firmware/avr/slot_timer.cpp: the
// lock-detect lines) and the virtual board (hil/vboard.cpp: the pins it drives), so that a pin
// number means the same port bit on both. Header-only, avr-g++ 5.4 portable (gnu++11, no C++
// library).
#ifndef HC_FIRMWARE_CORE_MEGA_PINS_HPP
#define HC_FIRMWARE_CORE_MEGA_PINS_HPP

#include <stdint.h>

namespace hc {
namespace mega {

static const uint8_t kPins = 70;       // digital pins 0..69 (A0..A15 are 54..69)
static const uint8_t kUartPins = 2;    // pins 0, 1: UART0, the link
static const uint8_t kAdcInputs = 16;  // ADC0..ADC15
static const uint8_t kPorts = 11;      // A..L without I

// Port index 0..10 and its letter.
static const char kPortLetter[kPorts] = {'A', 'B', 'C', 'D', 'E', 'F', 'G', 'H', 'J', 'K', 'L'};

// Digital pin -> port index << 3 | bit.
static const uint8_t kPinMap[kPins] = {
    4 << 3 | 0,  4 << 3 | 1,  4 << 3 | 4,  4 << 3 | 5,  6 << 3 | 5,  4 << 3 | 3,   // 0..5
    7 << 3 | 3,  7 << 3 | 4,  7 << 3 | 5,  7 << 3 | 6,  1 << 3 | 4,  1 << 3 | 5,   // 6..11
    1 << 3 | 6,  1 << 3 | 7,  8 << 3 | 1,  8 << 3 | 0,  7 << 3 | 1,  7 << 3 | 0,   // 12..17
    3 << 3 | 3,  3 << 3 | 2,  3 << 3 | 1,  3 << 3 | 0,  0 << 3 | 0,  0 << 3 | 1,   // 18..23
    0 << 3 | 2,  0 << 3 | 3,  0 << 3 | 4,  0 << 3 | 5,  0 << 3 | 6,  0 << 3 | 7,   // 24..29
    2 << 3 | 7,  2 << 3 | 6,  2 << 3 | 5,  2 << 3 | 4,  2 << 3 | 3,  2 << 3 | 2,   // 30..35
    2 << 3 | 1,  2 << 3 | 0,  3 << 3 | 7,  6 << 3 | 2,  6 << 3 | 1,  6 << 3 | 0,   // 36..41
    10 << 3 | 7, 10 << 3 | 6, 10 << 3 | 5, 10 << 3 | 4, 10 << 3 | 3, 10 << 3 | 2,  // 42..47
    10 << 3 | 1, 10 << 3 | 0, 1 << 3 | 3,  1 << 3 | 2,  1 << 3 | 1,  1 << 3 | 0,   // 48..53
    5 << 3 | 0,  5 << 3 | 1,  5 << 3 | 2,  5 << 3 | 3,  5 << 3 | 4,  5 << 3 | 5,   // 54..59 A0..
    5 << 3 | 6,  5 << 3 | 7,  9 << 3 | 0,  9 << 3 | 1,  9 << 3 | 2,  9 << 3 | 3,   // 60..65 A8..
    9 << 3 | 4,  9 << 3 | 5,  9 << 3 | 6,  9 << 3 | 7};                            // 66..69

// Port index (0..10) and bit (0..7) of digital pin `pin` < kPins.
inline uint8_t pin_port(uint8_t pin) {
  return static_cast<uint8_t>(kPinMap[pin] >> 3);
}
inline uint8_t pin_bit(uint8_t pin) {
  return static_cast<uint8_t>(kPinMap[pin] & 7u);
}

}  // namespace mega
}  // namespace hc

#endif  // HC_FIRMWARE_CORE_MEGA_PINS_HPP
