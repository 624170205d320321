// The firmware's ADC slot schedule: which channel each conversion of a frame reads, and in which
// slot. One owner for the board (firmware/app/slot_engine.hpp runs it), the HIL host (the order
// of a SAMPLES block's codes: hil/stimulus, hil/analog) and the closed-loop simulation
// (tools/sim_cmd). Header-only, avr-g++ 5.4 portable (gnu++11, no C++ library).
//
// A slot every 125 us (Timer1 compare at 8 kHz, 2000 CPU cycles at 16 MHz); a round is 8 slots,
// channels {0, 1, 2, 3, 4, 5, idle, idle} (channel = 3 * carrier + photodiode; dsp/adc.hpp's
// AdcSchedule default); 10 rounds make one 10 ms frame: 80 slots, 60 conversions, 10 per
// channel. Conversion i of a frame (the order of a SAMPLES block's codes) is channel i mod 6, in
// slot 8 * (i / 6) + i mod 6.
#ifndef HC_FIRMWARE_CORE_SCHEDULE_HPP
#define HC_FIRMWARE_CORE_SCHEDULE_HPP

#include <stdint.h>

#include "firmware/core/frame_pipeline.hpp"

namespace hc {
namespace fw {

static const uint8_t kSlotsPerRound = 8;
static const uint8_t kRoundsPerFrame = 10;
static const uint8_t kSlotsPerFrame = kSlotsPerRound * kRoundsPerFrame;   // 80
static const uint8_t kConversionsPerFrame = kChannels * kRoundsPerFrame;  // 60
static const uint8_t kSlotIdle = 0xFF;
static const uint16_t kSlotCycles = 2000;  // 125 us at 16 MHz

// Channel converted in slot s (0..79) of a frame, or kSlotIdle.
inline uint8_t slot_channel(uint8_t slot) {
  const uint8_t p = static_cast<uint8_t>(slot % kSlotsPerRound);
  return p < kChannels ? p : kSlotIdle;
}

// Channel of conversion i (0..59) of a frame.
inline uint8_t conversion_channel(uint8_t i) {
  return static_cast<uint8_t>(i % kChannels);
}

// Slot (0..79) of conversion i (0..59) of a frame.
inline uint8_t conversion_slot(uint8_t i) {
  return static_cast<uint8_t>((i / kChannels) * kSlotsPerRound + i % kChannels);
}

// Conversion index (0..59) of slot s (0..79) of a frame; s must convert (slot_channel(s) is not
// kSlotIdle).
inline uint8_t slot_conversion(uint8_t slot) {
  return static_cast<uint8_t>((slot / kSlotsPerRound) * kChannels + slot % kSlotsPerRound);
}

}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_CORE_SCHEDULE_HPP
