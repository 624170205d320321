// Timer1 slot schedule and the ADC (ATmega2560 at 16 MHz).
// Timer1 runs in CTC mode at clk/1 with OCR1A = 1999: a compare-A interrupt every 2000 cycles =
// 125 us, exact to the crystal, and its ISR is the only interrupt of the schedule (no ADC
// interrupt): in live mode it reads the previous slot's conversion, selects this slot's ADC input
// (the configuration's channel map) and starts its conversion (ADSC), then runs
// fw::SlotEngine::begin_slot() (firmware/app/slot_engine.hpp). The ADC runs at 16 MHz / 128 =
// 125 kHz (datasheet §26.4: 50..200 kHz for 10 bits), AVcc reference; a conversion takes 13 ADC
// clocks = 104 us, plus up to one ADC clock (8 us) until the prescaler's next edge, so it is done
// before the next slot. The sample-and-hold closes 1.5 ADC clocks after the start: 12..20 us
// after the slot begins, against the 15 us of the auto-triggered timing modelled in dsp/adc.hpp
// (the start is software-triggered
// so that idle slots convert nothing and simavr, whose auto-trigger is incomplete, runs it).
// Lock-detect inputs: any Mega digital pin 2..69 per carrier (proto::DeviceConfig::lock_pin,
// default D2 = PE4 and D3 = PE5), inputs without pull-up (the demodulator drives them), polarity
// per carrier; kLockPinNone: the carrier counts as locked. In live mode a carrier is locked for a
// frame if its line read locked at each of the frame's 10 samples (one per round, in the round's
// first idle slot).
#ifndef HC_FIRMWARE_AVR_SLOT_TIMER_HPP
#define HC_FIRMWARE_AVR_SLOT_TIMER_HPP

#include <stdint.h>

#include "firmware/app/slot_engine.hpp"
#include "firmware/core/protocol.hpp"

namespace hc {
namespace fw {
namespace hw {

// ADC on (with its 25-clock first conversion done once), lock inputs configured, Timer1 stopped.
void slot_timer_init();
// Starts the schedule at slot 0 of a new frame. source: SlotEngine::kSourceAdc (live: ADC inputs
// and lock pins from cfg) or kSourceFifo (HIL real-time, codes and lock bits popped from fifo).
void slot_timer_start(uint8_t source, const proto::DeviceConfig& cfg, BlockFifo* fifo);
// Stops the timer and any conversion; no more frames are published.
void slot_timer_stop();
bool slot_timer_running();
// Conversions lost because the previous one was still running at a slot start (0 unless
// interrupts are blocked for tens of us; each also shows as kFlagBadCount in its frame).
uint16_t slot_timer_late_conversions();
// The engine (frames are taken from it by the main loop: take_frame() with interrupts off).
SlotEngine& slot_engine();
// Lock inputs now (bit k = carrier k locked), with the pins and polarity of the last start.
uint8_t lock_inputs();

}  // namespace hw
}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_AVR_SLOT_TIMER_HPP
