// firmware/core/schedule.hpp: the order of a frame's conversions, against the slot table and the
// simulated ADC's default schedule (dsp/adc.hpp), which the golden codes were made with.
#include "firmware/core/schedule.hpp"

#include <gtest/gtest.h>

#include "dsp/adc.hpp"

namespace {

using namespace hc::fw;

TEST(ScheduleTest, ConversionIIsChannelIMod6InSlotEightTimesItsRoundPlusItsPosition) {
  for (uint8_t i = 0; i < kConversionsPerFrame; ++i) {
    EXPECT_EQ(conversion_channel(i), i % 6);
    EXPECT_EQ(conversion_slot(i), 8 * (i / 6) + i % 6);
    EXPECT_EQ(slot_channel(conversion_slot(i)), conversion_channel(i));
    EXPECT_EQ(slot_conversion(conversion_slot(i)), i);
  }
}

TEST(ScheduleTest, RoundIsSixChannelsThenTwoIdleSlots) {
  for (uint8_t s = 0; s < kSlotsPerFrame; ++s) {
    const uint8_t p = s % 8;
    EXPECT_EQ(slot_channel(s), p < 6 ? p : kSlotIdle) << int(s);
  }
  EXPECT_EQ(kConversionsPerFrame, 60);
}

TEST(ScheduleTest, EveryConvertingSlotIsOneConversionAndTheOthersAreIdle) {
  int converting = 0;
  for (uint8_t s = 0; s < kSlotsPerFrame; ++s) {
    if (slot_channel(s) == kSlotIdle) continue;
    ++converting;
    EXPECT_EQ(conversion_slot(slot_conversion(s)), s);
  }
  EXPECT_EQ(converting, kConversionsPerFrame);
}

TEST(ScheduleTest, IsTheSimulatedAdcsDefaultSchedule) {
  const hc::AdcScheduleParams p;
  ASSERT_EQ(p.round.size(), kSlotsPerRound);
  for (uint8_t s = 0; s < kSlotsPerRound; ++s)
    EXPECT_EQ(p.round[s], slot_channel(s) == kSlotIdle ? hc::kAdcIdle : slot_channel(s));
  EXPECT_EQ(p.rounds_per_frame, kRoundsPerFrame);
  EXPECT_EQ(p.num_channels, kChannels);
  // 50 samples of 2.5 us at 16 MHz: one slot's cycles.
  EXPECT_EQ(p.slot_samples * p.f_cpu_hz / hc::kFs, kSlotCycles);
}

}  // namespace
