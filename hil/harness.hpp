// Harness: one vector set through a board, and the checks of its result (docs/hil.md).
//
// run_set() configures the board for the set (SET_MODE idle with the counters reset, SET_CONFIG
// with the set's calibration and Z, heading from the host), then streams the set's SAMPLES
// blocks and collects every FRAME:
//   lockstep  at most `lockstep_in_flight` blocks in flight, each answered by its FRAME as fast
//             as the link and the board allow. Frames come back in block order, so a FRAME for
//             block j proves every earlier block in flight was lost; a timeout (both lost)
//             ends the wait for the oldest, and a FRAME that comes after its timeout is taken
//             back, never counted twice.
//   realtime  SET_MODE realtime, `prefill` blocks, then RealtimeFeed (below) keeps the board's
//             FIFO at the prefill level from what each FRAME says: the board's own 100 Hz clock
//             paces the run, and a lost block or FRAME is made up at the next FRAME. With
//             `seconds` the set repeats (frame_index keeps counting, frame i is the set's frame
//             i mod N) until that much was streamed. FRAMEs flagged as underrun while blocks
//             are still to come are FIFO underruns (the host did not keep the FIFO fed: a timing
//             failure); the first one after every block was sent and had time to arrive is the
//             FIFO drained, and ends the stream. Every wait is bounded: no FRAME at all for
//             frame_timeout, no new block's FRAME for stall_timeout, or the whole stream past
//             twice its length plus 10 s ends the run with a link failure saying so.
// Then GET_STATUS, SET_MODE idle, and evaluate().
//
// evaluate() fills the checks (hil/hil_result.hpp):
//   bit-exact  every received FRAME's compared fields (hil/frame_compare: the heading and every
//              carrier field) against frames.csv (any difference is a mismatch).
//   timing     period of the board's timestamps over consecutive frames (realtime: mean within
//              period_tolerance_pct of the set's 10 ms, std, min, max), host arrival intervals
//              (reported, not judged: the host's scheduler is not the board's clock), the
//              processing cycles of every frame against cycles_budget (lockstep with one block
//              in flight: the processing alone), the underruns.
//   accuracy   sim/analyze's statistics of the board's positions against truth.csv for the
//              set's accuracy carrier; p95 against the set's budget.
//   link       lost frames = blocks sent - frames received; the board's STATUS splits them into
//              blocks it never received (blocks_sent - blocks_received; its decoder counted the
//              damaged frames) and frames it sent that never arrived (frames_sent - FRAMEs
//              received; the host decoder and the board seq gaps counted them). Without fault
//              injection any loss fails the run; with it the run passes the link check only if
//              every loss is accounted for in those counters.
#ifndef HC_HIL_HARNESS_HPP
#define HC_HIL_HARNESS_HPP

#include <chrono>
#include <cstdint>
#include <functional>
#include <vector>

#include "hil/hil_result.hpp"
#include "hil/session.hpp"
#include "hil/stimulus.hpp"

namespace hc::hil {

struct HarnessOptions {
  HilMode mode = HilMode::Lockstep;
  double seconds = 0;     // realtime: stream this long, repeating the set (0: the set once)
  size_t max_frames = 0;  // 0: all (after `seconds`)
  // 1: nothing reaches the board while it processes a block, so a FRAME's cycles are the
  // processing alone (what the budget is for); 2 keeps the link busier (fault injection).
  size_t lockstep_in_flight = 1;
  // realtime: blocks sent before the first FRAME. The board starts its schedule at 4 queued
  // (firmware kRealtimePrefill); the rest is margin against host stalls: each block in the FIFO
  // is 10 ms the host may fall behind without an underrun. Capped at the board's FIFO
  // (HELLO_RESP fifo_capacity) less two blocks, so a block in transit never finds it full.
  size_t prefill = 6;
  // Longest wait for a FRAME (lockstep: also the adaptive wait's upper bound).
  std::chrono::milliseconds frame_timeout{1000};
  // realtime: longest time without the FRAME of a new block (underrun FRAMEs do not count)
  // before the run ends as a link failure.
  std::chrono::milliseconds stall_timeout{3000};
  // 1 ms of the 10 ms frame at 16 MHz (docs/performance.md). Judged in lockstep with one block in
  // flight, where a FRAME's cycles are the processing alone; in real time they include the slot and
  // UART interrupts that hit the frame's processing, and are reported, not judged.
  uint32_t cycles_budget = 16000;
  double period_tolerance_pct = 0.1;
  bool fault_injection = false;  // a FaultTransport is in the link: losses allowed if accounted
  std::function<void(const FrameRecord&)> on_record;        // each record once final
  std::function<void(size_t done, size_t total)> progress;  // every few frames
  std::function<bool()> should_stop;  // polled between frames: true ends the run (Ctrl-C)
};

SetResult run_set(Session& session, const BoardInfo& board, const Stimulus& st,
                  const HarnessOptions& o);

// The board made ready for a stream: SET_MODE idle with the counters reset, SET_CONFIG.
void configure_board(Session& session, const proto::DeviceConfig& config);
// configure_board(), then SET_MODE HIL lockstep with the counters reset: each SAMPLES block
// sent from here on is answered by its FRAME (Session::exchange).
void start_lockstep(Session& session, const proto::DeviceConfig& config);

// The frames a run streams: the set once, or repeated for `seconds` (realtime), or max_frames.
size_t frames_to_stream(const Stimulus& st, const HarnessOptions& o);
// Block i of the stream (frame_index i, the set's frame i mod N).
proto::SamplesMsg stream_block(const Stimulus& st, size_t i);

// Real-time flow control, apart from I/O: how many blocks to send on each FRAME so that the
// board's FIFO holds `target` blocks. A FRAME says how many blocks were queued behind its block
// when it closed (fifo_level; none in an underrun FRAME); blocks the host sent after that may
// still be on the wire. When it closed is the board's timestamp on the host's clock: the
// smallest (arrival - timestamp) seen so far is the offset of the two clocks plus the quickest
// FRAME's latency, so a FRAME read late (the host stalled) is not mistaken for a recent one. A
// block sent less than `transit_s` before that is taken as on its way (the link carries a block
// in 2 ms, a FRAME in 1.5 ms); one sent earlier and not in the FIFO was lost. So a lost block, a
// lost FRAME or an underrun is made up at the next FRAME heard, whatever it is, and nothing is
// sent twice: blocks go out in frame_index order, each once.
class RealtimeFeed {
 public:
  struct Decision {
    size_t send = 0;       // blocks to send now (the next ones in order)
    bool starved = false;  // an underrun FRAME while blocks were to come: the host's failure
    bool drained = false;  // every block was sent, had time to arrive, and the FIFO ran dry
  };
  // What one FRAME says: its block's frame_index, the blocks queued behind it (fifo_level /
  // codes per block), kFrameUnderrun, its timestamp_us; and when the host read it (seconds).
  struct Frame {
    uint32_t frame_index = 0;
    size_t fifo_blocks = 0;
    bool underrun = false;
    uint32_t board_us = 0;
    double host_s = 0;
  };
  RealtimeFeed(size_t total, size_t target, double transit_s);
  size_t next() const { return sent_at_.size(); }  // blocks sent so far = next frame_index
  size_t total() const { return total_; }
  // Record that block next() went out at host time t (seconds).
  void sent(double t);
  // The blocks to send before the first FRAME.
  size_t prefill() const;
  Decision on_frame(const Frame& f);
  // Blocks sent after the FRAME's close less transit_s and not known to be in the FIFO
  // (updates the clock offset with this FRAME).
  size_t in_flight(const Frame& f);

 private:
  size_t total_, target_;
  double transit_s_;
  std::vector<double> sent_at_;
  bool clock_known_ = false;
  uint32_t last_us_ = 0;
  double board_s_ = 0;  // the board's timestamp, unwrapped, seconds
  double min_offset_s_ = 0;
};

// The board's frames as the set's frames.csv table, and the truth rows that go with them (lost
// frames left out; a stream longer than the set repeats it, its time running on): what the
// accuracy check and `hypercube analyze LOG --set SET` compute the statistics on.
void board_frame_tables(const std::vector<FrameRecord>& records, const Stimulus& st,
                        vec::Table* frames, vec::Table* truth);

// The checks of a run whose records (and link.board_status) are filled.
void evaluate(SetResult& r, const Stimulus& st, const HarnessOptions& o);

}  // namespace hc::hil

#endif  // HC_HIL_HARNESS_HPP
