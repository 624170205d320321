// HilResult: everything one HIL run of one vector set established, for the console summary,
// the JSON summary, the JUnit XML and the HTML report (hil/report/report.hpp). Plain data.
//
// Verdicts and exit codes of `hypercube hil` (the worst over all sets, in this order):
//   5 link      the link failed (handshake, disconnect) or frames were lost that the link
//               accounting cannot explain, or (without fault injection) any frame was lost
//   1 mismatch  a frame the board computed differs from its golden frame, and the re-run of its
//               block in lockstep differs too (a difference that does not reproduce is link)
//   3 timing    real time: the board's clock (mean period of its timestamps, underrun frames
//               left out, off 10 ms by more than 0.1 %) or the host's starvation of the FIFO (an
//               underrun), or (lockstep with one block in flight, where a FRAME's cycles are the
//               processing alone) a frame's processing cycles over the budget
//   4 accuracy  position error over the set's budget
//   0 pass
//   2 is bad input (usage, a set that does not load, a missing ELF): no run.
#ifndef HC_HIL_HIL_RESULT_HPP
#define HC_HIL_HIL_RESULT_HPP

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "firmware/core/protocol.hpp"
#include "hil/frame_compare.hpp"
#include "hil/session.hpp"

namespace hc::hil {

enum class HilMode { Lockstep, Realtime, Analog };
const char* hil_mode_name(HilMode m);  // "lockstep", "realtime", "analog"

enum class Verdict { Pass = 0, Mismatch = 1, Timing = 3, Accuracy = 4, Link = 5 };
const char* verdict_name(Verdict v);  // "pass", "mismatch", "timing", "accuracy", "link"
// The run's exit code: the worst verdict by the order above.
int exit_code(const std::vector<Verdict>& verdicts);

struct TimingResult;
// What failed of a set's timing, by owner: "board clock" (the period of the board's
// timestamps), "host starvation" (FIFO underruns: the host did not keep the FIFO fed),
// "processing cycles" (over the budget); empty when the timing passed.
std::vector<std::string> timing_failures(const TimingResult& t);

// One block sent (realtime: also blocks whose FRAME never came).
struct FrameRecord {
  uint32_t frame_index = 0;
  bool received = false;
  proto::FrameMsg board{};    // valid when received
  double host_arrival_s = 0;  // session clock
  bool exact = false;         // every compared field equals the golden frame
  // Link accounting of a lost frame: why it is missing ("crc", "truncated", "board seq gap",
  // "block lost (board saw a gap)", "timeout", ...); empty when received.
  std::string lost_reason;
  // A FRAME that differed from its golden frame is confirmed before it counts as a mismatch:
  // its block is run again in lockstep (the FRAME is a function of the block and the
  // configuration). Reproduced: the re-run differs too (a mismatch). NotReproduced: the re-run
  // is the golden frame, so the first FRAME was damaged on the link past its CRC-16 (a link
  // fault; `board` then holds the re-run's FRAME). NoAnswer: no FRAME came back for the re-run
  // (counted as a mismatch: an unconfirmed difference never passes).
  enum class Recheck : uint8_t { None, Reproduced, NotReproduced, NoAnswer };
  Recheck recheck = Recheck::None;
};

// Real-time timing has two owners, judged apart: the board's clock (period_*: its timestamps
// over consecutive frames with no underrun between) and the host, which must keep the board's
// FIFO fed (underruns: FRAMEs flagged kFrameUnderrun while blocks were to come).
struct TimingResult {
  bool period_checked = false;  // real time only (lockstep runs as fast as the link allows)
  size_t periods = 0;           // consecutive received frame pairs used
  size_t periods_excluded = 0;  // consecutive pairs with an underrun frame between (not used)
  double period_mean_us = 0, period_std_us = 0, period_min_us = 0, period_max_us = 0;
  double period_error_pct = 0;  // (mean - 10 ms) / 10 ms * 100
  double period_tolerance_pct = 0.1;
  double host_jitter_std_us = 0, host_jitter_max_us = 0;  // host arrival intervals vs 10 ms
  uint32_t cycles_max = 0;
  double cycles_mean = 0;
  uint32_t cycles_budget = 16000;
  // The cycles are judged against the budget only where they are the processing alone
  // (lockstep, one block in flight); elsewhere they include interrupts and are reported.
  bool cycles_judged = false;
  uint32_t underruns = 0;  // frames flagged kFrameUnderrun, and the board's counter
  uint32_t underrun_counter = 0;
  double wall_s = 0;             // run duration on the host clock
  double frames_per_wall_s = 0;  // lockstep throughput
  bool period_ok = true, cycles_ok = true, underrun_ok = true;
};

struct AccuracyResult {
  bool available = false;  // the set has truth and the carrier had valid frames
  int carrier = 0;
  size_t frames_used = 0, frames_excluded = 0;
  double bias_x_mm = 0, bias_y_mm = 0, sigma_x_mm = 0, sigma_y_mm = 0;
  double mean_mm = 0, p95_mm = 0, max_mm = 0;
  std::optional<double> budget_mm;  // on p95
  std::optional<double> paper_sigma_x_mm, paper_sigma_y_mm;
  bool ok = true;
  // Per used frame, for the plots: world position estimate and truth, metres.
  std::vector<double> t_s, x_m, y_m, x_ref_m, y_ref_m;
};

struct LinkResult {
  LinkCounters host{};
  std::optional<proto::StatusMsg> board_status;  // GET_STATUS at the end of the run
  uint32_t blocks_sent = 0, frames_received = 0, frames_lost = 0;
  uint32_t frames_after_run = 0;  // realtime: FRAMEs of the FIFO draining after the last block's
  uint32_t frames_lost_accounted = 0;  // lost frames the counters explain
  uint32_t nak_fifo_full = 0, naks_other = 0;
  uint32_t timeouts = 0;
  // FRAMEs that differed from their golden frame while the re-run of their block did not: damaged
  // on the link past the CRC-16 (FrameRecord::Recheck::NotReproduced). With fault injection they
  // are accounted link faults; without, they fail the link.
  uint32_t frames_damaged_past_crc = 0;
  bool disconnected = false;
  bool fault_injection = false;  // a FaultTransport was in the link
  uint64_t faults_injected = 0;
  std::string failure;  // the link error that ended the run, if any
  bool ok = true;
};

// Analog mode only (virtual board): the firmware's own ADC conversions against the golden model.
struct AnalogResult {
  bool ran = false;
  uint64_t conversions = 0;
  uint64_t codes_equal_simavr_model = 0;  // traced code == simavr transfer of the injected mV
  uint64_t codes_equal_device_model = 0;  // traced code == dsp/adc ideal transfer of the mV
  int max_abs_diff_device_lsb = 0;
  uint64_t frames_exact_vs_traced_codes = 0, frames_compared = 0;
  // Every conversion traced once, from its input, at the level injected for it, and converted
  // as simavr's transfer says: otherwise the run is a mismatch.
  bool codes_ok = false;
  std::string note;
};

struct SetResult {
  std::string name, dir;
  HilMode mode = HilMode::Lockstep;
  std::string port;  // where the board was
  BoardInfo board;
  std::vector<FrameRecord> records;
  uint32_t frames_compared = 0, frames_exact = 0, frames_mismatched = 0;
  std::vector<Divergence> divergences;  // the first kMaxDivergences, in frame order
  TimingResult timing;
  AccuracyResult accuracy;
  LinkResult link;
  AnalogResult analog;
  Verdict verdict = Verdict::Pass;
  std::vector<std::string> notes;  // human-readable remarks for the report
  bool complete = false;           // false while running or if interrupted
};

// Divergences kept per set (the report's list); the counts cover every frame.
constexpr size_t kMaxDivergences = 20;
// Appends d to r.divergences up to kMaxDivergences.
void add_divergences(SetResult& r, const std::vector<Divergence>& d);

}  // namespace hc::hil

#endif  // HC_HIL_HIL_RESULT_HPP
