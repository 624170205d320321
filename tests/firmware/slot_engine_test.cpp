// The 125 us slot schedule (firmware/app/slot_engine.hpp; the slot table itself:
// schedule_test.cpp): how a frame closes, HIL real-time codes popped from the block FIFO in
// schedule order, and FIFO underruns and main-loop overruns flagged, never hidden.
#include "firmware/app/slot_engine.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace {

namespace fw = hc::fw;

// Runs one frame's 80 slot starts; in live mode every channel slot gets `code(ch, round)`.
template <typename CodeFn>
void run_frame(fw::SlotEngine& e, fw::BlockFifo* fifo, uint32_t t0_us, uint8_t lock, CodeFn code) {
  for (uint8_t s = 0; s < fw::kSlotsPerFrame; ++s) {
    const uint8_t ch = e.begin_slot(t0_us + 125u * s, lock, fifo);
    if (ch != fw::kSlotIdle && !fifo) e.add_conversion(ch, code(ch, s / fw::kSlotsPerRound));
  }
}

TEST(SlotEngineTest, LiveFrameClosesAtTheNextSlotZeroWithTenCodesPerChannel) {
  fw::SlotEngine e;
  e.reset(fw::SlotEngine::kSourceAdc);
  run_frame(e, nullptr, 1000, 0x03, [](uint8_t ch, int r) { return uint16_t(100 * ch + r); });
  fw::FrameInputs f;
  EXPECT_FALSE(e.take_frame(&f));  // not closed until the next frame's first slot
  e.begin_slot(1000 + 80 * 125, 0x03, nullptr);
  ASSERT_TRUE(e.take_frame(&f));
  EXPECT_EQ(f.t_us, 1000u + 80u * 125u);
  EXPECT_EQ(f.frame_index, 0u);
  EXPECT_EQ(f.lock_bits, 0x03);
  EXPECT_EQ(f.input_flags, 0);
  for (uint8_t ch = 0; ch < fw::kChannels; ++ch) {
    EXPECT_EQ(f.acc.count[ch], 10);
    EXPECT_EQ(f.acc.sum[ch], 10 * 100 * ch + 45);  // rounds 0..9
  }
  EXPECT_FALSE(e.take_frame(&f));
}

TEST(SlotEngineTest, LiveCarrierIsLockedOnlyIfItsLineWasLockedAtEverySlot) {
  fw::SlotEngine e;
  e.reset(fw::SlotEngine::kSourceAdc);
  for (uint8_t s = 0; s < fw::kSlotsPerFrame; ++s) e.begin_slot(0, s == 37 ? 0x01 : 0x03, nullptr);
  e.begin_slot(0, 0x03, nullptr);
  fw::FrameInputs f;
  ASSERT_TRUE(e.take_frame(&f));
  EXPECT_EQ(f.lock_bits, 0x01);
}

TEST(SlotEngineTest, RealtimeTakesTheBlocksCodesInScheduleOrder) {
  fw::BlockFifo fifo;
  fw::SampleBlock* b = fifo.reserve();
  ASSERT_NE(b, nullptr);
  for (uint8_t i = 0; i < fw::kConversionsPerFrame; ++i) b->code[i] = uint16_t(7 * i + 1);
  b->frame_index = 41;
  b->heading_turns = 0x12345678u;
  b->lock_bits = 0x02;
  b->gap_before = true;
  fifo.commit();
  fw::FrameAccumulator want;
  fw::accumulate_block(*b, want);

  fw::SlotEngine e;
  e.reset(fw::SlotEngine::kSourceFifo);
  run_frame(e, &fifo, 0, 0, [](uint8_t, int) { return uint16_t(0); });
  EXPECT_EQ(fifo.level(), 0);  // released after its last slot
  e.begin_slot(10000, 0, &fifo);
  fw::FrameInputs f;
  ASSERT_TRUE(e.take_frame(&f));
  for (uint8_t ch = 0; ch < fw::kChannels; ++ch) {
    EXPECT_EQ(f.acc.sum[ch], want.sum[ch]);
    EXPECT_EQ(f.acc.count[ch], 10);
  }
  EXPECT_EQ(f.frame_index, 41u);
  EXPECT_EQ(f.heading_turns, 0x12345678u);
  EXPECT_EQ(f.lock_bits, 0x02);
  EXPECT_TRUE(f.gap_before);
  EXPECT_EQ(f.input_flags, 0);
}

TEST(SlotEngineTest, EmptyFifoAtFrameStartIsAnUnderrunFlaggedAndCounted) {
  fw::BlockFifo fifo;
  fw::SlotEngine e;
  e.reset(fw::SlotEngine::kSourceFifo);
  run_frame(e, &fifo, 0, 0, [](uint8_t, int) { return uint16_t(0); });
  EXPECT_EQ(e.underruns(), 1);  // counted when the frame began
  e.begin_slot(10000, 0, &fifo);
  fw::FrameInputs f;
  ASSERT_TRUE(e.take_frame(&f));
  EXPECT_EQ(f.input_flags & fw::kInputUnderrun, fw::kInputUnderrun);
  for (uint8_t ch = 0; ch < fw::kChannels; ++ch) EXPECT_EQ(f.acc.count[ch], 0);
}

TEST(SlotEngineTest, FrameNotTakenBeforeTheNextClosesIsAnOverrun) {
  fw::SlotEngine e;
  e.reset(fw::SlotEngine::kSourceAdc);
  for (int frame = 0; frame < 3; ++frame) {
    run_frame(e, nullptr, 0, 3, [](uint8_t, int) { return uint16_t(1); });
  }
  e.begin_slot(0, 3, nullptr);
  fw::FrameInputs f;
  ASSERT_TRUE(e.take_frame(&f));
  EXPECT_EQ(e.overruns(), 2);
  EXPECT_EQ(f.input_flags & fw::kInputOverrun, fw::kInputOverrun);
  EXPECT_EQ(f.frame_index, 2u);
}

TEST(SlotEngineTest, BlockFifoHoldsItsDepthAndRefusesMore) {
  fw::BlockFifo fifo;
  for (uint8_t i = 0; i < fw::kBlockFifoDepth; ++i) {
    ASSERT_NE(fifo.reserve(), nullptr);
    fifo.commit();
  }
  EXPECT_TRUE(fifo.full());
  EXPECT_EQ(fifo.reserve(), nullptr);
  fifo.release();
  EXPECT_NE(fifo.reserve(), nullptr);
}

// The slot interrupt's shortcuts (firmware/avr/slot_timer.cpp): begin_inner_slot() for live
// slots 1..5, begin_round() after each round's idle gap and begin_round_in_frame() for the
// rounds that do not close a frame must leave the engine exactly as the begin_slot() calls they
// replace. Two engines run the same three frames, one slot call at a
// time or through the shortcuts the interrupt takes, with lock lines dropping at some samples;
// every closed frame must be the same, field by field.
void expect_same_frame(const fw::FrameInputs& a, const fw::FrameInputs& b) {
  for (uint8_t ch = 0; ch < fw::kChannels; ++ch) {
    EXPECT_EQ(a.acc.sum[ch], b.acc.sum[ch]);
    EXPECT_EQ(a.acc.count[ch], b.acc.count[ch]);
    EXPECT_EQ(a.acc.max_code[ch], b.acc.max_code[ch]);
  }
  EXPECT_EQ(a.t_us, b.t_us);
  EXPECT_EQ(a.lock_bits, b.lock_bits);
  EXPECT_EQ(a.heading_turns, b.heading_turns);
  EXPECT_EQ(a.input_flags, b.input_flags);
  EXPECT_EQ(a.fifo_level, b.fifo_level);
  EXPECT_EQ(a.frame_index, b.frame_index);
  EXPECT_EQ(a.gap_before, b.gap_before);
}

TEST(SlotEngineTest, InterruptShortcutsLeaveTheEngineAsTheSlotCallsTheyReplace) {
  fw::SlotEngine ref;
  fw::SlotEngine fast;
  ref.reset(fw::SlotEngine::kSourceAdc);
  fast.reset(fw::SlotEngine::kSourceAdc);
  int frames = 0;
  int interrupts = 0;
  uint16_t code = 7;
  uint32_t t = 1000;  // the time at the slot being begun
  while (frames < 3) {
    ASSERT_LT(++interrupts, 1000);
    const uint8_t pos = ref.slot() % fw::kSlotsPerRound;
    uint8_t ch = fw::kSlotIdle;
    if (pos == 6) {
      // after the idle gap: slots 6, 7 and the next round's slot 0 in one interrupt
      const uint8_t lock = interrupts % 3 == 0 ? 0x01 : 0x03;
      // (begin_round_in_frame() when the round is not the frame's last, as the interrupt does)
      const bool in_frame = fast.next_round_in_frame();
      EXPECT_EQ(in_frame, ref.slot() != fw::kSlotsPerFrame - 2);
      ref.begin_slot(0, lock, nullptr);
      ref.begin_slot(0, 0xFF, nullptr);
      t += 2 * 125;
      ch = ref.begin_slot(t, 0xFF, nullptr);
      if (in_frame) {
        fast.begin_round_in_frame(lock);
        EXPECT_EQ(ch, 0);
      } else {
        EXPECT_EQ(fast.begin_round(t, lock, nullptr), ch);
      }
    } else if (pos == 0) {  // the very first slot
      EXPECT_FALSE(fast.next_slot_inner());
      ch = ref.begin_slot(t, 0xFF, nullptr);
      EXPECT_EQ(fast.begin_slot(t, 0xFF, nullptr), ch);
    } else {
      EXPECT_TRUE(fast.next_slot_inner()) << interrupts;
      ch = ref.begin_slot(0, 0xFF, nullptr);
      EXPECT_EQ(ch, pos);
      EXPECT_EQ(fast.begin_inner_slot(), pos < fw::kChannels - 1);
    }
    EXPECT_EQ(fast.next_slot_inner(), ref.slot() % fw::kSlotsPerRound >= 1 &&
                                          ref.slot() % fw::kSlotsPerRound < fw::kChannels);
    ASSERT_EQ(ref.slot(), fast.slot()) << interrupts;
    // the slot's conversion, filed before the next slot begins (codes > 1023 too: clamped)
    if (ch != fw::kSlotIdle) {
      code = static_cast<uint16_t>((code * 37u + 11u) % 1100u);
      ref.add_conversion(ch, code);
      fast.add_conversion(ch, code);
    }
    t += 125;
    fw::FrameInputs fa;
    fw::FrameInputs fb;
    const bool got = ref.take_frame(&fa);
    ASSERT_EQ(fast.take_frame(&fb), got) << interrupts;
    if (got) {
      expect_same_frame(fa, fb);
      ++frames;
    }
  }
  EXPECT_EQ(interrupts, 1 + 3 * 60);  // 6 interrupts a round, and the first slot
}

// The same for HIL real time: begin_round() takes the codes from the FIFO's blocks and frees
// each at its frame's end exactly as the three slot calls do (the inner slots keep begin_slot).
TEST(SlotEngineTest, RoundShortcutTakesTheFifoBlocksAsTheSlotCallsDo) {
  fw::BlockFifo fifo_ref;
  fw::BlockFifo fifo_fast;
  for (uint8_t k = 0; k < 3; ++k) {  // three blocks, then an underrun
    fw::SampleBlock* a = fifo_ref.reserve();
    fw::SampleBlock* b = fifo_fast.reserve();
    ASSERT_NE(a, nullptr);
    ASSERT_NE(b, nullptr);
    for (uint8_t i = 0; i < fw::kConversionsPerFrame; ++i)
      a->code[i] = b->code[i] = static_cast<uint16_t>((i * 53u + k * 7u) % 1024u);
    a->frame_index = b->frame_index = 40u + k;
    a->heading_turns = b->heading_turns = 0x12345678u * (k + 1u);
    a->lock_bits = b->lock_bits = static_cast<uint8_t>(k);
    a->gap_before = b->gap_before = k == 1;
    fifo_ref.commit();
    fifo_fast.commit();
  }
  fw::SlotEngine ref;
  fw::SlotEngine fast;
  ref.reset(fw::SlotEngine::kSourceFifo);
  fast.reset(fw::SlotEngine::kSourceFifo);
  int frames = 0;
  uint32_t t = 500;
  for (int interrupts = 0; frames < 4; ++interrupts) {
    ASSERT_LT(interrupts, 1000);
    if (ref.slot() % fw::kSlotsPerRound == 6) {
      ref.begin_slot(0, 0xFF, &fifo_ref);
      ref.begin_slot(0, 0xFF, &fifo_ref);
      t += 2 * 125;
      EXPECT_EQ(fast.begin_round(t, 0xFF, &fifo_fast), ref.begin_slot(t, 0xFF, &fifo_ref));
    } else {
      EXPECT_FALSE(fast.next_slot_inner());
      EXPECT_EQ(fast.begin_slot(t, 0xFF, &fifo_fast), ref.begin_slot(t, 0xFF, &fifo_ref));
    }
    ASSERT_EQ(ref.slot(), fast.slot());
    ASSERT_EQ(fifo_ref.level(), fifo_fast.level());
    t += 125;
    fw::FrameInputs fa;
    fw::FrameInputs fb;
    const bool got = ref.take_frame(&fa);
    ASSERT_EQ(fast.take_frame(&fb), got);
    if (got) {
      expect_same_frame(fa, fb);
      ++frames;
    }
  }
  EXPECT_EQ(ref.underruns(), fast.underruns());
  EXPECT_GE(ref.underruns(), 1);
}

}  // namespace
