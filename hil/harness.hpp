// Harness: one vector set through a board, and the checks of its result (issue 6; docs/hil.md).
//
// run_set() configures the board for the set (SET_MODE idle with the counters reset, SET_CONFIG
// with the set's calibration and Z, heading from the host), then streams the set's SAMPLES
// blocks and collects every FRAME:
//   lockstep  at most `lockstep_in_flight` blocks in flight, each answered by its FRAME as fast
//             as the link and the board allow. Frames come back in block order, so a FRAME for
//             block j proves every earlier block in flight was lost; a timeout (both lost)
//             ends the wait for the oldest, and a FRAME that comes after its timeout is taken
//             back, never counted twice.
//   realtime  SET_MODE realtime, `prefill` blocks, then one block per FRAME: the board's own
//             100 Hz clock paces the run. With `seconds` the set repeats (frame_index keeps
//             counting, frame i is the set's frame i mod N) until that much was streamed.
//             FRAMEs flagged as underrun before the last block's FRAME are FIFO underruns (a
//             timing failure); those after it are the FIFO draining at the end.
// Then GET_STATUS, SET_MODE idle, and evaluate().
//
// evaluate() fills the checks (hil/hil_result.hpp):
//   bit-exact  every received FRAME's frame_index, heading and per-carrier flags, S_phi, S_psi,
//              X, Y against frames.csv (EXPECT_EQ semantics: any difference is a mismatch).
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
  // 1 ms of the 10 ms frame at 16 MHz (issue 5). Judged in lockstep with one block in flight,
  // where a FRAME's cycles are the processing alone; in real time they include the slot and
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

// The frames a run streams: the set once, or repeated for `seconds` (realtime), or max_frames.
size_t frames_to_stream(const Stimulus& st, const HarnessOptions& o);
// Block i of the stream (frame_index i, the set's frame i mod N).
proto::SamplesMsg stream_block(const Stimulus& st, size_t i);

// The checks of a run whose records (and link.board_status) are filled.
void evaluate(SetResult& r, const Stimulus& st, const HarnessOptions& o);

}  // namespace hc::hil

#endif  // HC_HIL_HARNESS_HPP
