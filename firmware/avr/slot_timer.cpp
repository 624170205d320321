#include "firmware/avr/slot_timer.hpp"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "firmware/avr/cycle_counter.hpp"
#include "firmware/core/mega_pins.hpp"

namespace hc {
namespace fw {
namespace hw {

namespace {
SlotEngine g_engine;
BlockFifo* g_fifo = 0;
uint8_t g_adc_pin[kChannels] = {0, 1, 2, 3, 4, 5};
volatile uint8_t g_pending_channel = kSlotIdle;  // channel of the conversion in progress
volatile uint16_t g_late = 0;  // slots whose conversion was lost (previous one still running)
bool g_live = false;
// Lock-detect line of each carrier: its PINx register (0: none, always locked), bit mask and
// the level that means locked.
volatile uint8_t* g_lock_reg[kCarriers] = {0, 0};
uint8_t g_lock_mask[kCarriers] = {0, 0};
uint8_t g_lock_level[kCarriers] = {0, 0};

// PINx of port index 0..10 (mega::kPinMap's; DDRx is PINx + 1, PORTx is PINx + 2 on this part).
volatile uint8_t* pin_register(uint8_t port) {
  switch (port) {
    case 0:
      return &PINA;
    case 1:
      return &PINB;
    case 2:
      return &PINC;
    case 3:
      return &PIND;
    case 4:
      return &PINE;
    case 5:
      return &PINF;
    case 6:
      return &PING;
    case 7:
      return &PINH;
    case 8:
      return &PINJ;
    case 9:
      return &PINK;
    default:
      return &PINL;
  }
}

void configure_lock_pins(const proto::DeviceConfig& cfg) {
  for (uint8_t k = 0; k < kCarriers; ++k) {
    const uint8_t pin = cfg.lock_pin[k];
    if (pin == proto::kLockPinNone || pin >= mega::kPins) {
      g_lock_reg[k] = 0;
      continue;
    }
    volatile uint8_t* reg = pin_register(mega::pin_port(pin));
    const uint8_t mask = static_cast<uint8_t>(1u << mega::pin_bit(pin));
    reg[1] = static_cast<uint8_t>(reg[1] & ~mask);  // DDRx: input
    reg[2] = static_cast<uint8_t>(reg[2] & ~mask);  // PORTx: no pull-up
    g_lock_reg[k] = reg;
    g_lock_mask[k] = mask;
    g_lock_level[k] = (cfg.lock_active_high >> k) & 1u ? mask : 0;
  }
}
volatile bool g_running = false;
// GPIOR0 bits: the next slot interrupt is not a lean one; with kRoundSlotBit too, it is a live
// round's end that does not close the frame (see TIMER1_COMPA_vect below).
const uint8_t kFullSlotBit = 0;
const uint8_t kRoundSlotBit = 1;

const uint8_t kAdcsraBase = _BV(ADEN) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);  // /128

inline void select_input(uint8_t pin) {
  // AVcc reference (REFS0), right-adjusted; inputs 8..15 need MUX5 in ADCSRB.
  if (pin & 0x08u) {
    ADCSRB |= _BV(MUX5);
  } else {
    ADCSRB &= static_cast<uint8_t>(~_BV(MUX5));
  }
  ADMUX = static_cast<uint8_t>(_BV(REFS0) | (pin & 0x07u));
}
}  // namespace

uint8_t lock_inputs() {
  uint8_t bits = 0;
  for (uint8_t k = 0; k < kCarriers; ++k) {
    volatile uint8_t* reg = g_lock_reg[k];
    if (!reg || (*reg & g_lock_mask[k]) == g_lock_level[k])
      bits = static_cast<uint8_t>(bits | (1u << k));
  }
  return bits;
}

void slot_timer_init() {
  TCCR1B = 0;
  TIMSK1 = 0;
  // ADC on; the first conversion after ADEN takes 25 ADC clocks (initialises the analog
  // circuit): do it now, so every scheduled one takes 13.
  ADCSRB = 0;
  select_input(0);
  ADCSRA = kAdcsraBase | _BV(ADSC);
  while (ADCSRA & _BV(ADSC)) {
  }
  ADCSRA = kAdcsraBase | _BV(ADIF);  // clear the flag, interrupt enabled on start
}

void slot_timer_start(uint8_t source, const proto::DeviceConfig& cfg, BlockFifo* fifo) {
  slot_timer_stop();
  for (uint8_t c = 0; c < kChannels; ++c)
    g_adc_pin[c] = static_cast<uint8_t>(cfg.adc_input[c] & 0x0Fu);
  configure_lock_pins(cfg);
  g_fifo = fifo;
  g_live = source == SlotEngine::kSourceAdc;
  g_engine.reset(source);
  g_pending_channel = kSlotIdle;
  GPIOR0 = static_cast<uint8_t>((GPIOR0 | _BV(kFullSlotBit)) & ~_BV(kRoundSlotBit));  // full
  ADCSRA = kAdcsraBase | _BV(ADIF);
  TCCR1A = 0;
  TCNT1 = 0;
  OCR1A = kSlotCycles - 1u;
  TIFR1 = _BV(OCF1A);
  TIMSK1 = _BV(OCIE1A);
  g_running = true;
  TCCR1B = _BV(WGM12) | _BV(CS10);  // CTC on OCR1A, clk/1
}

void slot_timer_stop() {
  const uint8_t sreg = SREG;
  cli();
  TCCR1B = 0;
  TIMSK1 = 0;
  TIFR1 = _BV(OCF1A);
  ADCSRA = kAdcsraBase | _BV(ADIF);  // no interrupt; a conversion in progress just finishes
  g_pending_channel = kSlotIdle;
  g_running = false;
  SREG = sreg;
}

bool slot_timer_running() {
  return g_running;
}

uint16_t slot_timer_late_conversions() {
  const uint8_t sreg = SREG;
  cli();
  const uint16_t n = g_late;
  SREG = sreg;
  return n;
}

SlotEngine& slot_engine() {
  return g_engine;
}

}  // namespace hw
}  // namespace fw
}  // namespace hc

using namespace hc::fw;
using namespace hc::fw::hw;

// One interrupt per conversion slot does all the ADC work (no ADC interrupt): it reads the
// previous conversion (finished 104 us after its start, before this slot began), starts this
// slot's first, so its sample instant sits a fixed few cycles after the compare match whatever
// the bookkeeping costs (frame close at slot 0), then files the previous code and runs the engine.
// The round's two idle slots get no interrupt of their own: after slot 5 the compare period is
// stretched to 3 slots (OCR1A = 5999; CTC takes a new TOP at once, and the ISR runs long before
// TCNT1 reaches it), and the next round's slot-0 interrupt runs the engine through slots 6 and 7
// before its own (same sequence of begin_slot calls, 6000 interrupts/s instead of 8000).
// A conversion still running at a slot start (only if interrupts were blocked for > 20 us) is
// dropped and counted rather than attributed to the wrong channel.
//
// Two handlers, chosen by GPIOR0 bit kFullSlotBit (set by the handler before, for the slot
// after it): the full one for every slot of the FIFO source and for slot 0 of each round in
// live mode (lock sample, the idle slots, frame close), and a lean one for live slots 1..5 (5 of
// every 6 interrupts), which only moves the ADC on and files the code. The vector itself is
// naked: SBIC on GPIOR0 and a JMP change no register and no flag, so each handler is a complete
// interrupt routine (avr-gcc's signal prologue) that saves only the registers it uses; one
// handler with both paths would save the full path's 22 registers on every slot.
extern "C" void __vector_hc_slot_full(void) __attribute__((signal, used, externally_visible));
extern "C" void __vector_hc_slot_round(void) __attribute__((signal, used, externally_visible));
extern "C" void __vector_hc_slot_inner(void) __attribute__((naked, used, externally_visible));

ISR(TIMER1_COMPA_vect, ISR_NAKED) {
  __asm__ __volatile__(
      "sbis %[io], %[full]\n\t"
      "jmp __vector_hc_slot_inner\n\t"
      "sbic %[io], %[round]\n\t"
      "jmp __vector_hc_slot_round\n\t"
      "jmp __vector_hc_slot_full" ::[io] "I"(_SFR_IO_ADDR(GPIOR0)),
      [full] "I"(kFullSlotBit), [round] "I"(kRoundSlotBit));
}

// Live mode, slot 1..5 of a round: the steps the full handler takes for such a slot (ADC read,
// the next conversion started, FrameAccumulator::add() of the previous code, begin_inner_slot()),
// in assembly: SREG and eight registers saved, where avr-gcc's prologue for the C form also
// saved r0, r1 and RAMPZ and its body was longer (176 cycles). The channel of the pending
// conversion is always 0..5 or kSlotIdle here (g_pending_channel is only ever set to a slot
// position), so add()'s channel test is not repeated. The same sequence in C is the full
// handler's live path.
static_assert(offsetof(FrameInputs, acc) == 0, "the lean handler addresses cur_->acc at cur_");
void __vector_hc_slot_inner(void) {
  __asm__ __volatile__(
      "push r24\n\t"
      "in r24, __SREG__\n\t"
      "push r24\n\t"
      "push r25\n\t"
      "push r22\n\t"
      "push r23\n\t"
      "push r26\n\t"
      "push r27\n\t"
      "push r30\n\t"
      "push r31\n\t"
      "lds r24, %[adcsra]\n\t"
      "sbrc r24, %[adsc]\n\t"
      "rjmp 8f\n\t"           // still converting: drop it, start nothing
      "lds r25, %[pend]\n\t"  // prev: the pending conversion's channel
      "cpi r25, %[idle]\n\t"
      "breq 1f\n\t"
      "lds r22, %[adcl]\n\t"  // code = ADC (low byte first)
      "lds r23, %[adcl]+1\n\t"
      "1:\n\t"
      "lds r30, %[eng]+%[oslot]\n\t"
      "andi r30, %[posmask]\n\t"  // pos = slot % 8 (1..5)
      "sts %[pend], r30\n\t"
      "ldi r31, 0\n\t"
      "subi r30, lo8(-(%[pins]))\n\t"
      "sbci r31, hi8(-(%[pins]))\n\t"
      "ld r24, Z\n\t"           // ADC input of channel pos
      "lds r30, %[adcsrb]\n\t"  // MUX5 = bit 3 of the input
      "andi r30, %[nmux5]\n\t"
      "sbrc r24, 3\n\t"
      "ori r30, %[mux5]\n\t"
      "sts %[adcsrb], r30\n\t"
      "andi r24, 7\n\t"
      "ori r24, %[refs0]\n\t"
      "sts %[admux], r24\n\t"
      "ldi r24, %[start]\n\t"
      "sts %[adcsra], r24\n\t"
      "cpi r25, %[idle]\n\t"
      "breq 5f\n\t"
      // add(prev, code): X = cur + prev (count), Z = cur + 2 prev (sum, max_code)
      "lds r30, %[eng]+%[ocur]\n\t"
      "lds r31, %[eng]+%[ocur]+1\n\t"
      "movw r26, r30\n\t"
      "add r26, r25\n\t"
      "brcc 2f\n\t"
      "inc r27\n\t"
      "2:\n\t"
      "add r30, r25\n\t"
      "brcc 3f\n\t"
      "inc r31\n\t"
      "3:\n\t"
      "add r30, r25\n\t"
      "brcc 4f\n\t"
      "inc r31\n\t"
      "4:\n\t"
      "ldd r24, Z+%[omax]\n\t"  // if (code > max_code) max_code = code
      "ldd r25, Z+%[omax]+1\n\t"
      "cp r24, r22\n\t"
      "cpc r25, r23\n\t"
      "brsh 6f\n\t"
      "std Z+%[omax], r22\n\t"
      "std Z+%[omax]+1, r23\n\t"
      "6:\n\t"
      "cpi r23, 4\n\t"  // c = min(code, 1023)
      "brlo 7f\n\t"
      "ldi r22, 0xFF\n\t"
      "ldi r23, 3\n\t"
      "7:\n\t"
      "adiw r26, %[ocount]\n\t"
      "ld r24, X\n\t"
      "cpi r24, %[maxconv]\n\t"  // if (count < 64) sum += c
      "brsh 9f\n\t"
      "ld r25, Z\n\t"
      "add r25, r22\n\t"
      "st Z, r25\n\t"
      "ldd r25, Z+1\n\t"
      "adc r25, r23\n\t"
      "std Z+1, r25\n\t"
      "9:\n\t"
      "cpi r24, 255\n\t"  // if (count < 255) ++count
      "breq 5f\n\t"
      "inc r24\n\t"
      "st X, r24\n\t"
      "5:\n\t"
      // begin_inner_slot(): ++pos, ++slot; after slot 5 the idle slots have no interrupt
      "lds r24, %[eng]+%[opos]\n\t"
      "inc r24\n\t"
      "sts %[eng]+%[opos], r24\n\t"
      "lds r25, %[eng]+%[oslot]\n\t"
      "inc r25\n\t"
      "sts %[eng]+%[oslot], r25\n\t"
      "cpi r24, %[nch]\n\t"
      "brlo 10f\n\t"
      "cpi r25, %[lastgap]\n\t"  // the next interrupt closes the round: the frame too?
      "breq 11f\n\t"
      "sbi %[gpior], %[rbit]\n\t"  // no: the round handler
      "11:\n\t"
      "sbi %[gpior], %[bit]\n\t"  // not a lean slot
      "ldi r25, hi8(%[gap])\n\t"  // OCR1A = 3 slots - 1, high byte first
      "sts %[ocr1a]+1, r25\n\t"
      "ldi r25, lo8(%[gap])\n\t"
      "sts %[ocr1a], r25\n\t"
      "10:\n\t"
      "pop r31\n\t"
      "pop r30\n\t"
      "pop r27\n\t"
      "pop r26\n\t"
      "pop r23\n\t"
      "pop r22\n\t"
      "pop r25\n\t"
      "pop r24\n\t"
      "out __SREG__, r24\n\t"
      "pop r24\n\t"
      "reti\n\t"
      "8:\n\t"
      "lds r24, %[late]\n\t"
      "lds r25, %[late]+1\n\t"
      "adiw r24, 1\n\t"
      "sts %[late]+1, r25\n\t"
      "sts %[late], r24\n\t"
      "ldi r24, %[idle]\n\t"
      "sts %[pend], r24\n\t"
      "rjmp 5b" ::[adcsra] "i"(_SFR_MEM_ADDR(ADCSRA)),
      [adsc] "n"(ADSC), [adcl] "i"(_SFR_MEM_ADDR(ADCL)), [adcsrb] "i"(_SFR_MEM_ADDR(ADCSRB)),
      [admux] "i"(_SFR_MEM_ADDR(ADMUX)), [ocr1a] "i"(_SFR_MEM_ADDR(OCR1AL)),
      [gpior] "I"(_SFR_IO_ADDR(GPIOR0)), [bit] "I"(kFullSlotBit), [rbit] "I"(kRoundSlotBit),
      [lastgap] "n"(kSlotsPerFrame - 2u), [pend] "i"(&g_pending_channel), [late] "i"(&g_late),
      [pins] "i"(g_adc_pin), [eng] "i"(&g_engine), [oslot] "n"(SlotEngine::slot_offset()),
      [opos] "n"(SlotEngine::pos_offset()), [ocur] "n"(SlotEngine::cur_offset()),
      [omax] "n"(offsetof(FrameAccumulator, max_code)),
      [ocount] "n"(offsetof(FrameAccumulator, count)), [idle] "n"(kSlotIdle),
      [posmask] "n"(kSlotsPerRound - 1), [nch] "n"(kChannels),
      [maxconv] "n"(kMaxConversionsPerChannel), [mux5] "n"(_BV(MUX5)),
      [nmux5] "n"(0xFF & ~_BV(MUX5)), [refs0] "n"(_BV(REFS0)),
      [start] "n"(kAdcsraBase | _BV(ADIF) | _BV(ADSC)), [gap] "i"(3u * kSlotCycles - 1u));
}

// Live mode, the interrupt after a round's idle gap when the round is not the frame's last (9
// of every 10): the full handler's steps for it without the frame close (the FIFO and
// micros_in_isr() are not reached), so it saves fewer registers.
void __vector_hc_slot_round(void) {
  OCR1A = kSlotCycles - 1u;
  const uint8_t prev = g_pending_channel;
  if (ADCSRA & _BV(ADSC)) {
    g_late = static_cast<uint16_t>(g_late + 1u);  // still converting: drop it, start nothing
    g_pending_channel = kSlotIdle;
  } else {
    uint16_t code = 0;
    if (prev != kSlotIdle) code = ADC;
    g_pending_channel = 0;  // slot 0 of the next round converts channel 0
    select_input(g_adc_pin[0]);
    ADCSRA = kAdcsraBase | _BV(ADIF) | _BV(ADSC);
    if (prev != kSlotIdle) g_engine.add_conversion(prev, code);
  }
  g_engine.begin_round_in_frame(lock_inputs());
  GPIOR0 = static_cast<uint8_t>(GPIOR0 & ~(_BV(kFullSlotBit) | _BV(kRoundSlotBit)));  // lean next
}

void __vector_hc_slot_full(void) {
  uint8_t slot = g_engine.slot();
  const bool after_gap = slot % kSlotsPerRound == kChannels;  // the engine still expects slot 6
  if (after_gap) {
    OCR1A = kSlotCycles - 1u;
    slot = static_cast<uint8_t>(slot + 2u == kSlotsPerFrame ? 0 : slot + 2u);
  }
  const uint8_t pos = static_cast<uint8_t>(slot % kSlotsPerRound);  // 0..5 here
  if (g_live) {
    const uint8_t prev = g_pending_channel;
    uint16_t code = 0;
    bool have = false;
    if (ADCSRA & _BV(ADSC)) {
      g_late = static_cast<uint16_t>(g_late + 1u);  // still converting: drop it, start nothing
      g_pending_channel = kSlotIdle;
    } else {
      if (prev != kSlotIdle) {
        code = ADC;
        have = true;
      }
      g_pending_channel = pos;
      select_input(g_adc_pin[pos]);
      ADCSRA = kAdcsraBase | _BV(ADIF) | _BV(ADSC);
    }
    if (have) g_engine.add_conversion(prev, code);  // before slot 0 closes the frame
  }
  if (after_gap) {
    // Lock lines sampled once per round (10 samples per frame), the two idle slots and this one.
    const uint8_t lock = g_live ? lock_inputs() : 0xFFu;
    const uint32_t t_us = slot == 0 ? micros_in_isr() : 0;  // used at frame close only
    g_engine.begin_round(t_us, lock, g_fifo);
  } else {
    g_engine.begin_slot(slot == 0 ? micros_in_isr() : 0, 0xFFu, g_fifo);
  }
  if (pos == kChannels - 1u) OCR1A = 3u * kSlotCycles - 1u;  // skip the idle slots' interrupts
  if (g_engine.next_slot_inner()) {
    GPIOR0 = static_cast<uint8_t>(GPIOR0 & ~(_BV(kFullSlotBit) | _BV(kRoundSlotBit)));
  } else {
    GPIOR0 = static_cast<uint8_t>((GPIOR0 | _BV(kFullSlotBit)) & ~_BV(kRoundSlotBit));
  }
}
