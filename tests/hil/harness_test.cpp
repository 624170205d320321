// The harness's inputs and checks without a board (hil/stimulus.hpp, hil/harness.hpp
// evaluate()): a vector set as SAMPLES blocks, and what a run's records make of bit-exactness,
// link accounting and the verdict. The runs on the virtual board are tests/cmake/hil_harness.cmake.
#include "hil/harness.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "hil/stimulus.hpp"

namespace hc::hil {
namespace {

namespace fs = std::filesystem;
namespace p = hc::proto;
const fs::path kRepo = fs::path(__FILE__).parent_path().parent_path().parent_path();
const std::string kXyTable = (kRepo / "vectors/sets/xy_table").string();

const Stimulus& xy_table() {
  static const Stimulus s = load_stimulus(kXyTable);
  return s;
}

TEST(StimulusTest, BlocksCarryTheSetsCodesInTheFirmwaresScheduleOrder) {
  const Stimulus& s = xy_table();
  const vec::VectorSet set(kXyTable);
  const vec::Table adc = set.load("adc");
  ASSERT_EQ(s.blocks.size(), s.golden.rows());
  for (size_t f : {size_t{0}, size_t{7}, s.blocks.size() - 1}) {
    const p::SamplesMsg& b = s.blocks[f];
    EXPECT_EQ(b.h.frame_index, f);
    ASSERT_EQ(b.h.count, 60);
    for (size_t i = 0; i < 60; ++i) {
      EXPECT_EQ(adc.at(f * 60 + i, adc.col("channel")), static_cast<int64_t>(i % 6));
      EXPECT_EQ(b.codes[i], adc.at(f * 60 + i, adc.col("code")));
    }
    EXPECT_EQ(b.h.heading_turns, s.golden.at(f, s.golden.col("heading_turns")));
    EXPECT_EQ(b.h.lock_bits & 1, s.golden.at(f, sim::frames_col(0, "locked")));
  }
}

TEST(StimulusTest, BoardConfigurationIsTheSetsFirmwareObjectWithTheHeadingFromTheHost) {
  const Stimulus& s = xy_table();
  EXPECT_EQ(s.config.pipeline.z_um, 1500000);
  EXPECT_EQ(s.config.pipeline.cal[0].phi.a2, s.setup.config.cal[0].phi.a2);
  EXPECT_EQ(s.config.heading_source, p::kHeadingFromHost);
  EXPECT_EQ(s.frame_period_us, 10000.0);
  ASSERT_TRUE(s.budget_mm.has_value());
  EXPECT_EQ(*s.budget_mm, 40.0);
  EXPECT_EQ(s.accuracy_carrier, 0);
}

TEST(StimulusTest, AFolderThatIsNotASetIsRefusedNamingIt) {
  try {
    load_stimulus((kRepo / "vectors/scenarios").string());
    FAIL() << "a folder of scenarios loaded as a set";
  } catch (const StimulusError& e) {
    EXPECT_NE(std::string(e.what()).find("is not a vector set"), std::string::npos) << e.what();
  }
}

// A run in which the board answered every block with its golden frame.
SetResult perfect_run(const Stimulus& s, size_t frames) {
  SetResult r;
  r.mode = HilMode::Lockstep;
  r.records.resize(frames);
  for (size_t i = 0; i < frames; ++i) {
    FrameRecord& rec = r.records[i];
    rec.frame_index = static_cast<uint32_t>(i);
    rec.received = true;
    rec.board.frame_index = rec.frame_index;
    rec.board.heading_turns = s.blocks[i].h.heading_turns;
    rec.board.cycles = 13000;
    rec.board.timestamp_us = static_cast<uint32_t>(10000 * i);
    for (int k = 0; k < 2; ++k) rec.board.carrier[k] = golden_carrier(s, i, k);
    rec.host_arrival_s = 0.01 * static_cast<double>(i);
  }
  r.link.blocks_sent = static_cast<uint32_t>(frames);
  p::StatusMsg st{};
  st.blocks_received = st.frames_sent = static_cast<uint32_t>(frames);
  r.link.board_status = st;
  return r;
}

TEST(HarnessTest, GoldenFramesPassEveryCheck) {
  SetResult r = perfect_run(xy_table(), 100);
  evaluate(r, xy_table(), HarnessOptions{});
  EXPECT_EQ(r.verdict, Verdict::Pass);
  EXPECT_EQ(r.frames_exact, 100u);
  EXPECT_TRUE(r.accuracy.available);
  EXPECT_TRUE(r.accuracy.ok);
}

TEST(HarnessTest, OneChangedBitIsAMismatchReportedWithFrameFieldExpectedAndGot) {
  SetResult r = perfect_run(xy_table(), 100);
  const int32_t want = r.records[42].board.carrier[0].x_um;
  r.records[42].board.carrier[0].x_um ^= 1;
  evaluate(r, xy_table(), HarnessOptions{});
  EXPECT_EQ(r.verdict, Verdict::Mismatch);
  EXPECT_EQ(r.frames_mismatched, 1u);
  ASSERT_EQ(r.divergences.size(), 1u);
  EXPECT_EQ(r.divergences[0].frame, 42u);
  EXPECT_EQ(r.divergences[0].field, "c0_x_um");
  EXPECT_EQ(r.divergences[0].expected, want);
  EXPECT_EQ(r.divergences[0].got, want ^ 1);
}

TEST(HarnessTest, ALostFrameFailsTheLinkWithoutFaultInjection) {
  SetResult r = perfect_run(xy_table(), 100);
  r.records[10].received = false;
  r.link.board_status->frames_sent = 100;  // the board sent it; the host never got it
  r.link.host.board_seq_missing = 1;
  evaluate(r, xy_table(), HarnessOptions{});
  EXPECT_EQ(r.link.frames_lost, 1u);
  EXPECT_EQ(r.verdict, Verdict::Link);
}

TEST(HarnessTest, WithFaultInjectionLossesPassOnlyWhenTheCountersExplainThem) {
  HarnessOptions o;
  o.fault_injection = true;
  SetResult r = perfect_run(xy_table(), 100);
  r.records[10].received = r.records[11].received = false;
  r.link.board_status->blocks_received = 99;  // block 10 never reached the board...
  r.link.board_status->frames_sent = 99;
  r.link.board_status->rx_crc = 1;  // ...its decoder saw a bad CRC
  r.link.host.rx.crc = 1;           // frame 11 arrived damaged
  r.link.host.board_seq_missing = 1;
  evaluate(r, xy_table(), o);
  EXPECT_EQ(r.link.frames_lost, 2u);
  EXPECT_EQ(r.link.frames_lost_accounted, 2u);
  EXPECT_EQ(r.verdict, Verdict::Pass);

  // The same losses with a board that claims to have received everything and a host that saw
  // nothing damaged and no gap: frames vanished without trace.
  r.link.board_status->blocks_received = 100;
  r.link.board_status->frames_sent = 100;
  r.link.host.rx.crc = 0;
  r.link.host.board_seq_missing = 0;
  evaluate(r, xy_table(), o);
  EXPECT_LT(r.link.frames_lost_accounted, r.link.frames_lost);
  EXPECT_EQ(r.verdict, Verdict::Link);
}

TEST(HarnessTest, LockstepCyclesOverTheBudgetAreATimingFailure) {
  SetResult r = perfect_run(xy_table(), 100);
  r.records[3].board.cycles = 16001;
  evaluate(r, xy_table(), HarnessOptions{});
  EXPECT_EQ(r.timing.cycles_max, 16001u);
  EXPECT_EQ(r.verdict, Verdict::Timing);
}

TEST(HarnessTest, RealTimePeriodOffByMoreThanATenthOfAPercentIsATimingFailure) {
  SetResult r = perfect_run(xy_table(), 100);
  r.mode = HilMode::Realtime;
  for (size_t i = 0; i < 100; ++i)
    r.records[i].board.timestamp_us = static_cast<uint32_t>(10011 * i);  // +0.11 %
  evaluate(r, xy_table(), HarnessOptions{});
  EXPECT_TRUE(r.timing.period_checked);
  EXPECT_FALSE(r.timing.period_ok);
  EXPECT_EQ(r.verdict, Verdict::Timing);
}

TEST(HarnessTest, RepeatedStreamKeepsCountingFrameIndexOverTheSetsFrames) {
  HarnessOptions o;
  o.mode = HilMode::Realtime;
  o.seconds = 5;
  EXPECT_EQ(frames_to_stream(xy_table(), o), 500u);
  const p::SamplesMsg b = stream_block(xy_table(), 445);
  EXPECT_EQ(b.h.frame_index, 445u);
  EXPECT_EQ(b.codes[0], xy_table().blocks[5].codes[0]);
}

TEST(HarnessTest, ExitCodeIsTheWorstVerdictLinkFirst) {
  EXPECT_EQ(exit_code({}), 0);
  EXPECT_EQ(exit_code({Verdict::Pass, Verdict::Accuracy}), 4);
  EXPECT_EQ(exit_code({Verdict::Accuracy, Verdict::Timing}), 3);
  EXPECT_EQ(exit_code({Verdict::Timing, Verdict::Mismatch}), 1);
  EXPECT_EQ(exit_code({Verdict::Mismatch, Verdict::Link, Verdict::Pass}), 5);
}

}  // namespace
}  // namespace hc::hil
