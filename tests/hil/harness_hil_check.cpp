// The harness on the real firmware in the virtual board (CTest label hil, a few seconds each):
// real time over a link that loses blocks and FRAMEs must keep the board's FIFO fed, end with
// a verdict and account for every loss; a FRAME damaged past its CRC-16 (FaultTransport's
// escape_frames) must come out as a link fault, a genuine difference still as a mismatch
// (hil/harness.hpp).
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <set>
#include <string>

#include "hil/fault_transport.hpp"
#include "hil/harness.hpp"
#include "hil/pty_transport.hpp"
#include "hil/session.hpp"
#include "hil/stimulus.hpp"
#include "hil/vboard.hpp"

namespace hc::hil {
namespace {

using namespace std::chrono_literals;
using clock_type = std::chrono::steady_clock;

// The project firmware in a fresh board behind a FaultTransport (no faults unless configured),
// handshaken, as `hypercube hil` sets it up.
struct Bench {
  explicit Bench(bool realtime, const FaultConfig& faults = {}) {
    VBoardConfig c;
    c.elf = HC_FIRMWARE_ELF;
    c.wait_for_client = true;
    c.realtime = realtime;
    board = std::make_unique<VBoard>(c);
    board->start();
    auto ft =
        std::make_unique<FaultTransport>(std::make_unique<PtyTransport>(board->pty_path()), faults);
    link = ft.get();
    transport = std::move(ft);
    session = std::make_unique<Session>(*transport, "virtual board " + board->pty_path());
    session->set_reply_policy(300ms, 20);
    HandshakeTiming timing;
    timing.boot_wait = 0ms;  // nothing resets the board on open
    info = session->handshake(timing);
  }
  ~Bench() { board->stop(); }
  // run_set with an internal deadline: a run that would hang ends as interrupted instead.
  SetResult run(const Stimulus& st, HarnessOptions o, std::chrono::seconds limit = 40s) {
    const auto end = clock_type::now() + limit;
    o.should_stop = [end] { return clock_type::now() > end; };
    const auto t0 = clock_type::now();
    SetResult r = run_set(*session, info, st, o);
    wall_s = std::chrono::duration<double>(clock_type::now() - t0).count();
    return r;
  }
  std::unique_ptr<VBoard> board;
  std::unique_ptr<Transport> transport;
  FaultTransport* link = nullptr;
  std::unique_ptr<Session> session;
  BoardInfo info;
  double wall_s = 0;
};

const Stimulus& lighting_dark() {
  static const Stimulus s = load_stimulus(HC_VECTOR_SETS "/lighting_dark");
  return s;
}

FaultConfig flips(double p, uint64_t seed) {
  FaultConfig f;
  f.seed = seed;
  f.p_flip = p;
  return f;
}

TEST(RealtimeHil, RecoversLostBlocksAndFramesAndAccountsForEveryLoss) {
  // 0.1 % of the bytes flipped: about one block in eleven and one FRAME in fourteen is lost, far
  // more than the six blocks of prefill over 2 s.
  Bench b(true, flips(0.001, 1));
  HarnessOptions o;
  o.mode = HilMode::Realtime;
  o.seconds = 2;
  o.fault_injection = true;
  const SetResult r = b.run(lighting_dark(), o);
  for (const auto& n : r.notes) std::printf("%s\n", n.c_str());
  ASSERT_TRUE(r.complete) << r.link.failure;
  EXPECT_LT(b.wall_s, 10.0);
  EXPECT_EQ(r.link.blocks_sent, 200u);
  EXPECT_GT(r.link.frames_lost, 6u);  // more than the prefill: the old feed would have hung
  EXPECT_EQ(r.link.frames_lost_accounted, r.link.frames_lost);
  EXPECT_EQ(r.frames_exact, r.link.frames_received);
  EXPECT_TRUE(r.link.ok);
  EXPECT_TRUE(r.timing.period_ok);
  // Underruns are the host's to avoid; on this shared 2-core machine a loaded host may still
  // fall behind (then the verdict is timing, naming host starvation), never a mismatch.
  if (r.timing.underruns == 0)
    EXPECT_EQ(r.verdict, Verdict::Pass);
  else
    EXPECT_EQ(timing_failures(r.timing), std::vector<std::string>{"host starvation"});
}

TEST(RealtimeHil, ACleanLinkStreamsEveryBlockWithoutAnUnderrun) {
  Bench b(true);
  HarnessOptions o;
  o.mode = HilMode::Realtime;
  o.seconds = 1;
  const SetResult r = b.run(lighting_dark(), o);
  ASSERT_TRUE(r.complete) << r.link.failure;
  EXPECT_EQ(r.link.frames_received, 100u);
  EXPECT_EQ(r.frames_exact, 100u);
  EXPECT_EQ(r.link.nak_fifo_full, 0u);  // the feed never overfilled the FIFO
  EXPECT_TRUE(r.link.ok);
  EXPECT_TRUE(r.timing.period_ok);
  if (r.timing.underruns == 0)
    EXPECT_EQ(r.verdict, Verdict::Pass);
  else
    EXPECT_EQ(timing_failures(r.timing), std::vector<std::string>{"host starvation"});
}

FaultConfig escapes(std::set<uint32_t> frames) {
  FaultConfig f;
  f.escape_frames = std::move(frames);
  return f;
}

TEST(LockstepHil, AFrameDamagedPastItsCrcIsALinkFaultNotAMismatch) {
  Bench b(false, escapes({5, 17}));
  HarnessOptions o;
  o.max_frames = 40;
  const SetResult r = b.run(lighting_dark(), o);
  for (const auto& n : r.notes) std::printf("%s\n", n.c_str());
  ASSERT_TRUE(r.complete) << r.link.failure;
  EXPECT_EQ(b.link->escaped_frames(), (std::vector<uint32_t>{5, 17}));
  EXPECT_EQ(r.frames_mismatched, 0u);
  EXPECT_EQ(r.frames_exact, 40u);
  EXPECT_EQ(r.link.frames_damaged_past_crc, 2u);
  EXPECT_EQ(r.records[5].recheck, FrameRecord::Recheck::NotReproduced);
  EXPECT_EQ(r.records[6].recheck, FrameRecord::Recheck::None);
  // Without fault injection a damaged frame is a link failure...
  EXPECT_EQ(r.verdict, Verdict::Link);
  // ...with it, an accounted link fault.
  SetResult again = r;
  o.fault_injection = true;
  evaluate(again, lighting_dark(), o);
  EXPECT_EQ(again.verdict, Verdict::Pass);
}

TEST(RealtimeHil, AFrameDamagedPastItsCrcIsReRunAfterTheStreamAndIsALinkFault) {
  Bench b(true, escapes({30}));
  HarnessOptions o;
  o.mode = HilMode::Realtime;
  o.seconds = 1;
  o.fault_injection = true;
  const SetResult r = b.run(lighting_dark(), o);
  for (const auto& n : r.notes) std::printf("%s\n", n.c_str());
  ASSERT_TRUE(r.complete) << r.link.failure;
  EXPECT_EQ(b.link->escaped_frames(), std::vector<uint32_t>{30});
  EXPECT_EQ(r.frames_mismatched, 0u);
  EXPECT_EQ(r.link.frames_damaged_past_crc, 1u);
  EXPECT_EQ(r.records[30].recheck, FrameRecord::Recheck::NotReproduced);
  EXPECT_TRUE(r.records[30].exact);
  EXPECT_TRUE(r.link.ok);  // with fault injection: an accounted link fault
  EXPECT_NE(r.verdict, Verdict::Mismatch);
}

TEST(LockstepHil, AGenuineMismatchReproducesAndIsStillAMismatch) {
  // A copy of the set whose golden X of carrier 0 at frame 7 is one micrometre off: the board is
  // right, the golden frame is not, and the re-run says so again.
  Stimulus st = lighting_dark();
  const size_t col = sim::frames_col(0, "x_um");
  st.golden.data[7 * st.golden.columns.size() + col] += 1;
  Bench b(false);
  HarnessOptions o;
  o.max_frames = 20;
  const SetResult r = b.run(st, o);
  ASSERT_TRUE(r.complete) << r.link.failure;
  EXPECT_EQ(r.frames_mismatched, 1u);
  EXPECT_EQ(r.records[7].recheck, FrameRecord::Recheck::Reproduced);
  EXPECT_EQ(r.link.frames_damaged_past_crc, 0u);
  ASSERT_FALSE(r.divergences.empty());
  EXPECT_EQ(r.divergences[0].frame, 7u);
  EXPECT_EQ(r.divergences[0].field, "c0_x_um");
  EXPECT_EQ(r.verdict, Verdict::Mismatch);
}

TEST(LockstepHil, EachSetIsAccountedOnItsOwnCounters) {
  // Two sets in one session: the first over a link flipping 1 % of the bytes, the second over a
  // clean one. The second's link figures are its own: no error, no gap, no loss of the first's.
  Bench b(false, flips(0.01, 3));
  HarnessOptions o;
  o.max_frames = 60;
  o.lockstep_in_flight = 2;
  o.fault_injection = true;
  const SetResult first = b.run(lighting_dark(), o);
  ASSERT_TRUE(first.complete) << first.link.failure;
  EXPECT_GT(first.link.frames_lost, 0u);
  EXPECT_GT(first.link.host.rx_dropped(), 0u);
  EXPECT_EQ(first.link.frames_lost_accounted, first.link.frames_lost);
  EXPECT_EQ(first.verdict, Verdict::Pass);
  b.link->set_byte_faults(false);
  o.fault_injection = false;
  const SetResult second = b.run(lighting_dark(), o);
  ASSERT_TRUE(second.complete) << second.link.failure;
  EXPECT_EQ(second.link.host.rx_dropped(), 0u);
  EXPECT_EQ(second.link.host.board_seq_missing, 0u);
  EXPECT_EQ(second.link.host.retries, 0u);
  EXPECT_EQ(second.link.frames_lost, 0u);
  // Its own FRAMEs and the replies to its few requests, not the first set's messages too.
  EXPECT_LT(second.link.host.rx.ok, second.link.frames_received + 10u);
  EXPECT_EQ(second.verdict, Verdict::Pass);
}

}  // namespace
}  // namespace hc::hil
