// The harness's inputs and checks without a board (hil/stimulus.hpp, hil/harness.hpp
// evaluate()): a vector set as SAMPLES blocks, and what a run's records make of bit-exactness,
// link accounting and the verdict. The runs on the virtual board are tests/cmake/hil_harness.cmake.
#include "hil/harness.hpp"

#include <gtest/gtest.h>

#include <deque>
#include <filesystem>
#include <map>

#include "dsp/prng.hpp"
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

TEST(HarnessTest, OneBoardReceiveErrorCoversOneLostBlockNotFive) {
  HarnessOptions o;
  o.fault_injection = true;
  SetResult r = perfect_run(xy_table(), 100);
  for (size_t i = 95; i < 100; ++i) r.records[i].received = false;  // the last five blocks
  r.link.board_status->blocks_received = 95;
  r.link.board_status->frames_sent = 95;
  r.link.board_status->rx_crc = 1;  // one damaged frame seen: it covers one of the five
  evaluate(r, xy_table(), o);
  EXPECT_EQ(r.link.frames_lost, 5u);
  EXPECT_EQ(r.link.frames_lost_accounted, 1u);
  EXPECT_EQ(r.verdict, Verdict::Link);
  // Five missing indices (blocks lost before later ones arrived) cover five.
  for (size_t i = 95; i < 100; ++i) r.records[i].received = true;
  for (size_t i = 40; i < 45; ++i) r.records[i].received = false;
  r.link.board_status->rx_crc = 0;
  r.link.board_status->block_gaps = 5;
  evaluate(r, xy_table(), o);
  EXPECT_EQ(r.link.frames_lost_accounted, 5u);
  EXPECT_EQ(r.verdict, Verdict::Pass);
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
  EXPECT_EQ(timing_failures(r.timing), std::vector<std::string>{"board clock"});
}

TEST(HarnessTest, UnderrunsAreTheHostsStarvationNotASlowBoardClock) {
  // The board's clock is 10,000 +- 4 us, but the host left it without a block twice (3 and 1
  // underrun frames before frames 40 and 70): their intervals are 40 and 20 ms.
  SetResult r = perfect_run(xy_table(), 100);
  r.mode = HilMode::Realtime;
  uint32_t t = 0;
  uint16_t underruns = 0;
  for (size_t i = 0; i < 100; ++i) {
    const uint16_t before = i == 40 ? 3 : i == 70 ? 1 : 0;
    t += static_cast<uint32_t>(10000 * (1 + before) + (i % 3 == 0 ? 4 : i % 3 == 1 ? -4 : 0));
    underruns = static_cast<uint16_t>(underruns + before);
    r.records[i].board.timestamp_us = t;
    r.records[i].board.fifo_underruns = underruns;
  }
  r.timing.underruns = 4;
  evaluate(r, xy_table(), HarnessOptions{});
  EXPECT_EQ(r.timing.periods, 97u);
  EXPECT_EQ(r.timing.periods_excluded, 2u);
  EXPECT_NEAR(r.timing.period_mean_us, 10000.0, 0.1);
  EXPECT_LE(r.timing.period_max_us, 10008.0);
  EXPECT_TRUE(r.timing.period_ok);
  EXPECT_FALSE(r.timing.underrun_ok);
  EXPECT_EQ(r.verdict, Verdict::Timing);
  EXPECT_EQ(timing_failures(r.timing), std::vector<std::string>{"host starvation"});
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

// RealtimeFeed: what the host sends on each FRAME in real time.
TEST(RealtimeFeedTest, PrefillIsTheTargetOrTheWholeShortRun) {
  EXPECT_EQ(RealtimeFeed(500, 6, 0.03).prefill(), 6u);
  EXPECT_EQ(RealtimeFeed(3, 6, 0.03).prefill(), 3u);
}

// Sends n blocks at time t.
void send(RealtimeFeed& f, size_t n, double t) {
  for (size_t i = 0; i < n; ++i) f.sent(t);
}

// A FRAME that closed at board time `closed` s (the board's clock starts 7.3 s before the
// host's) and was read at `read` s.
RealtimeFeed::Frame frame(uint32_t index, size_t queued, double closed, double read,
                          bool underrun = false) {
  return {index, queued, underrun, static_cast<uint32_t>(std::llround((closed + 7.3) * 1e6)), read};
}

TEST(RealtimeFeedTest, EachFrameOfASteadyStreamAsksForOneBlock) {
  RealtimeFeed f(500, 6, 0.03);
  send(f, 6, 0.0);
  // Frame 0 closes with blocks 1..5 queued (its own block is consumed).
  const auto d = f.on_frame(frame(0, 5, 0.1, 0.1015));
  EXPECT_EQ(d.send, 1u);
  EXPECT_FALSE(d.starved);
  EXPECT_FALSE(d.drained);
}

TEST(RealtimeFeedTest, ALostFrameIsMadeUpAtTheNextOne) {
  RealtimeFeed f(500, 6, 0.03);
  send(f, 6, 0.0);
  EXPECT_EQ(f.on_frame(frame(0, 5, 0.1, 0.1015)).send, 1u);
  send(f, 1, 0.1015);
  // Frame 1's FRAME is lost: nothing sent for it. Frame 2 closes with blocks 3..6 queued.
  EXPECT_EQ(f.on_frame(frame(2, 4, 0.12, 0.1215)).send, 2u);
}

TEST(RealtimeFeedTest, ABlockSentJustBeforeTheFrameClosedIsOnItsWayNotSentAgain) {
  RealtimeFeed f(500, 6, 0.03);
  send(f, 6, 0.0);
  EXPECT_EQ(f.on_frame(frame(0, 5, 0.1, 0.1015)).send, 1u);
  send(f, 1, 0.1099);  // block 6, sent 0.1 ms before frame 1 closed: not in its FIFO level
  EXPECT_EQ(f.in_flight(frame(1, 4, 0.11, 0.1115)), 1u);
  EXPECT_EQ(f.on_frame(frame(1, 4, 0.11, 0.1115)).send, 1u);
}

TEST(RealtimeFeedTest, ABlockNotInTheFifoLongAfterItWasSentWasLostAndIsReplaced) {
  RealtimeFeed f(500, 6, 0.03);
  send(f, 7, 0.0);
  // Frame 1 closes 0.2 s later with four queued: one of blocks 2..6 never arrived.
  EXPECT_EQ(f.in_flight(frame(1, 4, 0.2, 0.2015)), 0u);
  EXPECT_EQ(f.on_frame(frame(1, 4, 0.2, 0.2015)).send, 2u);
}

TEST(RealtimeFeedTest, AnUnderrunWhileBlocksAreToComeRefillsTheWholeFifo) {
  RealtimeFeed f(500, 6, 0.03);
  send(f, 6, 0.0);
  const auto d = f.on_frame(frame(6, 0, 0.5, 0.5015, true));
  EXPECT_TRUE(d.starved);
  EXPECT_FALSE(d.drained);
  EXPECT_EQ(d.send, 6u);
  send(f, 6, 0.5015);
  // The next underrun FRAME 10 ms later: the six are on their way, nothing more.
  const auto e = f.on_frame(frame(7, 0, 0.51, 0.5115, true));
  EXPECT_TRUE(e.starved);
  EXPECT_EQ(e.send, 0u);
}

TEST(RealtimeFeedTest, AFrameReadLateAfterAHostStallIsJudgedByWhenItClosed) {
  RealtimeFeed f(500, 6, 0.03);
  send(f, 6, 0.0);
  EXPECT_EQ(f.on_frame(frame(0, 5, 0.1, 0.1015)).send, 1u);
  send(f, 1, 0.1015);
  // The host stalls; underrun FRAMEs pile up. It reads the first 0.3 s late and refills...
  EXPECT_EQ(f.on_frame(frame(7, 0, 0.2, 0.5, true)).send, 6u);
  send(f, 6, 0.5);
  // ...stalls again for 50 ms, and reads the next, which closed long before the refill was
  // sent: the refill is not in its FIFO level, but it is not lost either.
  EXPECT_EQ(f.on_frame(frame(8, 0, 0.21, 0.55, true)).send, 0u);
}

TEST(RealtimeFeedTest, TheFirstUnderrunAfterTheLastBlockHadTimeToArriveEndsTheStream) {
  RealtimeFeed f(8, 6, 0.03);
  send(f, 6, 0.0);
  EXPECT_EQ(f.on_frame(frame(0, 5, 0.05, 0.0515)).send, 1u);
  send(f, 1, 0.0515);
  EXPECT_EQ(f.on_frame(frame(1, 5, 0.06, 0.0615)).send, 1u);
  send(f, 1, 0.0615);
  EXPECT_EQ(f.on_frame(frame(2, 5, 0.07, 0.0715)).send, 0u);          // nothing left to send
  EXPECT_FALSE(f.on_frame(frame(8, 0, 0.08, 0.0815, true)).drained);  // block 7 may be coming
  EXPECT_TRUE(f.on_frame(frame(8, 0, 0.2, 0.2015, true)).drained);
}

// The board and a lossy link as a discrete simulation in 0.1 ms steps: the board takes a block
// from its FIFO at the start of every 10 ms frame (an underrun frame when it is empty) and sends
// the FRAME with the FIFO level when the frame closes; a FRAME reaches the host 1.5 ms later, a
// block the board 2 ms after it is sent. `lost(kind, n)` drops the n-th block ('b') or FRAME
// ('f'); while `asleep(t)` the host reads nothing (a stall), and it handles one FRAME a step.
struct FeedRun {
  size_t frames_received = 0, underruns = 0, max_fifo = 0;
  bool ended = false;
  double end_s = 0;
};
FeedRun simulate_feed(size_t total, const std::function<bool(char, size_t)>& lost,
                      const std::function<bool(double)>& asleep = {}) {
  constexpr size_t kFifo = 8;
  constexpr uint32_t kUnderrun = 0xFFFFFFFFu;
  RealtimeFeed feed(total, 6, 0.03);
  std::multimap<double, uint32_t> to_board;  // arrival time -> block index
  struct Sent {
    uint32_t index;
    size_t queued;
    double closed;
  };
  std::multimap<double, Sent> to_host;  // arrival time -> FRAME
  std::deque<uint32_t> fifo;
  size_t blocks = 0, frames = 0;
  FeedRun run;
  const auto host_send = [&](size_t n, double t) {
    for (size_t k = 0; k < n; ++k) {
      const auto idx = static_cast<uint32_t>(feed.next());
      feed.sent(t);
      if (!lost('b', blocks++)) to_board.emplace(t + 0.002, idx);
    }
  };
  host_send(feed.prefill(), 0.0);
  uint32_t current = kUnderrun;
  bool started = false, open = false;
  for (int tick = 0; tick < 200000 && !run.ended; ++tick) {
    const double t = tick * 1e-4;
    while (!to_board.empty() && to_board.begin()->first <= t) {
      fifo.push_back(to_board.begin()->second);
      to_board.erase(to_board.begin());
      run.max_fifo = std::max(run.max_fifo, fifo.size());
      EXPECT_LE(fifo.size(), kFifo) << "FIFO overflow at " << t << " s";
    }
    if (!started && fifo.size() >= 4) started = true;
    if (started && tick % 100 == 0) {  // a frame boundary: close the last, open the next
      if (open && !lost('f', frames++)) to_host.emplace(t + 0.0015, Sent{current, fifo.size(), t});
      open = true;
      current = kUnderrun;
      if (!fifo.empty()) {
        current = fifo.front();
        fifo.pop_front();
      }
    }
    if (to_host.empty() || to_host.begin()->first > t || (asleep && asleep(t))) continue;
    const Sent m = to_host.begin()->second;
    to_host.erase(to_host.begin());
    const bool underrun = m.index == kUnderrun;
    const auto d =
        feed.on_frame({underrun ? 0 : m.index, m.queued, underrun,
                       static_cast<uint32_t>(std::llround(m.closed * 1e6)) + 5000000u, t});
    if (d.drained) {
      run.ended = true;
      run.end_s = t;
      break;
    }
    if (d.starved) ++run.underruns;
    host_send(d.send, t);
    if (!underrun) {
      ++run.frames_received;
      if (m.index + 1 == total) {
        run.ended = true;
        run.end_s = t;
      }
    }
  }
  return run;
}

TEST(RealtimeFeedTest, ACleanLinkStreamsEveryFrameWithoutAnUnderrun) {
  const FeedRun r = simulate_feed(300, [](char, size_t) { return false; });
  EXPECT_TRUE(r.ended);
  EXPECT_EQ(r.frames_received, 300u);
  EXPECT_EQ(r.underruns, 0u);
  EXPECT_EQ(r.max_fifo, 6u);
}

TEST(RealtimeFeedTest, RecoversAfterSixLostFrames) {
  // FRAMEs 50..55 lost: the host hears nothing for 60 ms, the FIFO runs dry, the underrun FRAMEs
  // refill it and the stream goes on to its end.
  const FeedRun r =
      simulate_feed(300, [](char k, size_t n) { return k == 'f' && n >= 50 && n < 56; });
  EXPECT_TRUE(r.ended);
  EXPECT_EQ(r.frames_received, 294u);
  EXPECT_GT(r.underruns, 0u);
  EXPECT_LT(r.end_s, 3.5);
}

TEST(RealtimeFeedTest, LosingOneMessageInTenKeepsTheFifoFedAndEnds) {
  prng::Xoshiro256ss rng(7, 0);
  const FeedRun r = simulate_feed(1000, [&](char, size_t) { return rng.next() % 10 == 0; });
  EXPECT_TRUE(r.ended);
  EXPECT_EQ(r.underruns, 0u);  // six blocks of margin: a run of losses that long is rare
  EXPECT_GT(r.frames_received, 750u);
  EXPECT_LT(r.end_s, 10.5);
}

TEST(RealtimeFeedTest, HostStallsUnderrunTheFifoButNeverOverflowIt) {
  // 100 ms asleep, one FRAME handled, 50 ms asleep again: the FRAMEs read after the second
  // stall closed before the refill was sent (simulate_feed fails on an overflow).
  const FeedRun r = simulate_feed(
      400, [](char, size_t) { return false; },
      [](double t) { return (t >= 1.0 && t < 1.1) || (t >= 1.1001 && t < 1.15); });
  EXPECT_TRUE(r.ended);
  EXPECT_GT(r.underruns, 0u);
  EXPECT_LE(r.max_fifo, 8u);
  EXPECT_EQ(r.frames_received, 400u);
}

TEST(RealtimeFeedTest, AStreamWhoseLastBlocksAreLostEndsWhenTheFifoDrains) {
  const FeedRun r = simulate_feed(100, [](char k, size_t n) { return k == 'b' && n >= 97; });
  EXPECT_TRUE(r.ended);
  EXPECT_EQ(r.frames_received, 97u);
  EXPECT_EQ(r.underruns, 0u);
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
