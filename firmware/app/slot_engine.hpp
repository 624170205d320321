// The 125 us slot schedule shared by live and HIL real-time mode, and the FIFO of sample blocks
// that feeds HIL real-time mode. Pure C++ (gnu++11, no C++ library): the AVR drivers call it from
// the Timer1 and ADC interrupts, host tests call it directly.
//
// The schedule itself (slots, rounds, which channel each conversion reads) is
// firmware/core/schedule.hpp's.
//
// Concurrency: one producer and one consumer per queue, each index a single byte written by one
// side only (atomic on the AVR); data is written before the index that publishes it, with a
// compiler barrier between (hc_fw_barrier).
#ifndef HC_FIRMWARE_APP_SLOT_ENGINE_HPP
#define HC_FIRMWARE_APP_SLOT_ENGINE_HPP

#include <stddef.h>
#include <stdint.h>

#include "firmware/core/frame_pipeline.hpp"
#include "firmware/core/schedule.hpp"

#define hc_fw_barrier() __asm__ __volatile__("" ::: "memory")

namespace hc {
namespace fw {

static const uint8_t kBlockFifoDepth = 8;  // blocks (frames) of HIL real-time input: 80 ms

// One frame of HIL input (a SAMPLES message): the 60 codes in conversion order, the lock flags
// (bit k = carrier k locked), the heading (Q0.32 turns) the frame is to be processed with, the
// host's frame index and whether blocks were missing before this one.
struct SampleBlock {
  uint16_t code[kConversionsPerFrame];
  uint32_t frame_index;
  uint32_t heading_turns;
  uint8_t lock_bits;
  bool gap_before;
};

// A block's conversions into an accumulator, in schedule order (lockstep mode and tests).
inline void accumulate_block(const SampleBlock& b, FrameAccumulator& acc) {
  for (uint8_t i = 0; i < kConversionsPerFrame; ++i) {
    acc.add(conversion_channel(i), b.code[i]);
  }
}

// Single-producer (main loop: SAMPLES messages), single-consumer (slot ISR) ring of blocks.
class BlockFifo {
 public:
  BlockFifo() : head_(0), tail_(0) {}
  void clear() { tail_ = head_; }  // consumer side; the producer must be quiet
  uint8_t level() const { return static_cast<uint8_t>(head_ - tail_); }
  bool full() const { return level() >= kBlockFifoDepth; }
  // Producer: the slot to fill, or 0 when full; then commit() publishes it.
  SampleBlock* reserve() { return full() ? 0 : &blocks_[head_ % kBlockFifoDepth]; }
  void commit() {
    hc_fw_barrier();
    head_ = static_cast<uint8_t>(head_ + 1u);
  }
  // Consumer: the oldest block, or 0 when empty; release() frees it.
  const SampleBlock* front() const { return level() == 0 ? 0 : &blocks_[tail_ % kBlockFifoDepth]; }
  void release() {
    hc_fw_barrier();
    tail_ = static_cast<uint8_t>(tail_ + 1u);
  }

 private:
  SampleBlock blocks_[kBlockFifoDepth];
  volatile uint8_t head_;
  volatile uint8_t tail_;
};

// Frame-level flags the slot engine adds (the link's FRAME flags word, docs/protocol.md).
static const uint8_t kInputUnderrun = 0x01;  // HIL real-time: no block when the frame began
static const uint8_t kInputOverrun = 0x02;   // the previous frame was not taken in time (lost)

// What one closed frame hands to the main loop.
struct FrameInputs {
  FrameAccumulator acc;
  uint32_t t_us;           // board time when the frame closed (the end of its last slot)
  uint8_t lock_bits;       // bit k: carrier k locked (live: locked at every sample of the frame)
  uint32_t heading_turns;  // HIL real-time: from the block; live: filled by the main loop
  uint8_t input_flags;     // kInput*
  uint8_t fifo_level;      // blocks waiting when the frame closed (HIL real-time)
  uint32_t frame_index;    // HIL real-time: the block's; live: frames since the start
  bool gap_before;         // HIL real-time: the block's gap_before
};

// The schedule's state machine. begin_slot() runs at every slot start (Timer1 compare ISR):
// at slot 0 it closes the previous frame; it returns the slot's channel. In live mode the slot
// ISR delivers each conversion with add_conversion() (at the next slot, before begin_slot); in
// HIL real-time mode begin_slot() itself takes the code from the FIFO (source = kSourceFifo).
class SlotEngine {
 public:
  static const uint8_t kSourceAdc = 0;
  static const uint8_t kSourceFifo = 1;

  SlotEngine() { reset(kSourceAdc); }

  // Restart at slot 0 of a new frame, nothing published (interrupts off or timer stopped).
  void reset(uint8_t source) {
    source_ = source;
    slot_ = 0;
    pos_ = 0;
    code_ = 0;
    started_ = false;
    ready_ = false;
    cur_ = &frames_[0];
    done_ = &frames_[1];
    underruns_ = 0;
    overruns_ = 0;
    block_ = 0;
    next_index_ = 0;
    start_frame();
  }

  // Slot start. t_us: now (only read at slot 0); lock_bits: the lock lines now, 0xFF when not
  // sampled in this slot (ANDed over the frame; ignored with the FIFO source). Returns the
  // slot's channel or kSlotIdle; with the FIFO source the block's code for it is added here.
  // Kept branch-light for the 8 kHz interrupt: a running position in the round and a running
  // code index instead of divisions, a pointer to the frame being filled.
  uint8_t begin_slot(uint32_t t_us, uint8_t lock_bits, BlockFifo* fifo) {
    if (slot_ == 0) begin_frame(t_us, fifo);
    if (source_ == kSourceAdc) cur_->lock_bits &= lock_bits;
    const uint8_t ch = pos_ < kChannels ? pos_ : kSlotIdle;
    if (ch != kSlotIdle && block_) {
      cur_->acc.add(ch, block_->code[code_]);
      code_ = static_cast<uint8_t>(code_ + 1u);
    }
    pos_ = static_cast<uint8_t>(pos_ + 1u);
    if (pos_ == kSlotsPerRound) pos_ = 0;
    slot_ = static_cast<uint8_t>(slot_ + 1u);
    if (slot_ == kSlotsPerFrame) {
      slot_ = 0;
      if (block_ && fifo) {
        fifo->release();
        block_ = 0;
      }
    }
    return ch;
  }

  // The slot interrupt after a round's idle gap (the engine at slot 6 of a round): begin_slot()
  // for slots 6 and 7 (lock_bits sampled at slot 6) and for the next round's slot 0 (t_us read
  // there), in one call with the same state change; returns slot 0's channel.
  uint8_t begin_round(uint32_t t_us, uint8_t lock_bits, BlockFifo* fifo) {
    if (source_ == kSourceAdc) cur_->lock_bits &= lock_bits;
    pos_ = 0;
    slot_ = static_cast<uint8_t>(slot_ + 2u);
    if (slot_ == kSlotsPerFrame) {
      slot_ = 0;
      if (block_ && fifo) {
        fifo->release();
        block_ = 0;
      }
    }
    return begin_slot(t_us, 0xFFu, fifo);
  }

  // begin_round() for a live round that is not the frame's last (ADC source, slot_ + 2 !=
  // kSlotsPerFrame): no frame boundary and no FIFO block, so only the lock sample and the
  // positions change (slots 6, 7 and the next round's slot 0, whose channel is 0).
  void begin_round_in_frame(uint8_t lock_bits) {
    cur_->lock_bits &= lock_bits;
    pos_ = 1;
    slot_ = static_cast<uint8_t>(slot_ + 3u);
  }
  // True when the next begin_round() may be begin_round_in_frame().
  bool next_round_in_frame() const {
    return source_ == kSourceAdc && static_cast<uint8_t>(slot_ + 2u) != kSlotsPerFrame;
  }

  // Live mode: a conversion of the frame being filled (channel ch).
  void add_conversion(uint8_t ch, uint16_t code) { cur_->acc.add(ch, code); }

  // begin_slot() for a slot inside a round with the ADC source (slot 1..5 of the round, so
  // neither a frame's first slot nor its last, no FIFO block, no lock sample): the same state
  // change with nothing else to do. The lean path of the slot interrupt (firmware/avr/
  // slot_timer.cpp); true when the next slot is such a slot too.
  bool begin_inner_slot() {
    pos_ = static_cast<uint8_t>(pos_ + 1u);
    slot_ = static_cast<uint8_t>(slot_ + 1u);
    return pos_ < kChannels;
  }
  // Byte offsets of the state the lean slot handler reads and writes in assembly
  // (firmware/avr/slot_timer.cpp: slot_, pos_ and cur_, the frame being filled).
  static constexpr uint8_t slot_offset() { return offsetof(SlotEngine, slot_); }
  static constexpr uint8_t pos_offset() { return offsetof(SlotEngine, pos_); }
  static constexpr uint8_t cur_offset() { return offsetof(SlotEngine, cur_); }
  // True when the next begin_slot() may be begin_inner_slot(): ADC source, position 1..5.
  bool next_slot_inner() const { return source_ == kSourceAdc && pos_ >= 1 && pos_ < kChannels; }

  // Main loop: the latest closed frame, if one is waiting (call with interrupts off on the AVR,
  // or make sure no slot begins meanwhile: the copy is 46 bytes).
  bool take_frame(FrameInputs* out) {
    if (!ready_) return false;
    *out = *done_;
    ready_ = false;
    return true;
  }
  bool frame_ready() const { return ready_; }
  uint16_t underruns() const { return underruns_; }
  uint16_t overruns() const { return overruns_; }
  uint8_t slot() const { return slot_; }

 private:
  // Slot 0: close the previous frame (if any), open the next, take its block (FIFO source).
  void begin_frame(uint32_t t_us, BlockFifo* fifo) {
    if (started_) close_frame(t_us, fifo);
    started_ = true;
    start_frame();
    code_ = 0;
    pos_ = 0;
    if (source_ != kSourceFifo) return;
    block_ = fifo ? fifo->front() : 0;
    if (block_) {
      cur_->lock_bits = block_->lock_bits;
      cur_->heading_turns = block_->heading_turns;
      cur_->frame_index = block_->frame_index;
      cur_->gap_before = block_->gap_before;
    } else {
      cur_->input_flags |= kInputUnderrun;
      underruns_ = static_cast<uint16_t>(underruns_ + 1u);
    }
  }
  void start_frame() {
    FrameInputs& f = *cur_;
    f.frame_index = next_index_;  // live; HIL real-time overrides it from the block
    f.gap_before = false;
    f.acc.reset();
    f.t_us = 0;
    f.lock_bits = 0xFF;
    f.heading_turns = 0;
    f.input_flags = 0;
    f.fifo_level = 0;
  }
  void close_frame(uint32_t t_us, const BlockFifo* fifo) {
    FrameInputs& f = *cur_;
    f.t_us = t_us;
    next_index_ = f.frame_index + 1u;
    f.fifo_level = fifo ? fifo->level() : 0;
    if (ready_) {
      // The main loop did not take the previous frame: it is overwritten, and this one says so.
      f.input_flags |= kInputOverrun;
      overruns_ = static_cast<uint16_t>(overruns_ + 1u);
    }
    FrameInputs* t = done_;
    done_ = cur_;
    cur_ = t;
    ready_ = true;
  }

  FrameInputs frames_[2];
  FrameInputs* cur_;   // being filled by the slots
  FrameInputs* done_;  // the last closed frame
  const SampleBlock* block_;
  uint32_t next_index_;  // frame index the next frame gets (an underrun frame: the expected one)
  uint16_t underruns_;
  uint16_t overruns_;
  uint8_t source_;
  uint8_t slot_;  // 0..79
  uint8_t pos_;   // slot_ % 8
  uint8_t code_;  // conversions so far in this frame (index into the block)
  bool started_;
  volatile bool ready_;
};

}  // namespace fw
}  // namespace hc

#endif  // HC_FIRMWARE_APP_SLOT_ENGINE_HPP
