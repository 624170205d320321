// The 125 us slot schedule (firmware/app/slot_engine.hpp): which channel each slot converts, how
// a frame closes, HIL real-time codes popped from the block FIFO in schedule order, and FIFO
// underruns and main-loop overruns flagged, never hidden.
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

TEST(SlotEngineTest, RoundIsSixChannelsThenTwoIdleSlots) {
  for (uint8_t s = 0; s < fw::kSlotsPerFrame; ++s) {
    const uint8_t p = s % 8;
    EXPECT_EQ(fw::slot_channel(s), p < 6 ? p : fw::kSlotIdle) << int(s);
  }
  EXPECT_EQ(fw::kConversionsPerFrame, 60);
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

}  // namespace
