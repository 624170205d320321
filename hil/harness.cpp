#include "hil/harness.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

#include "hil/frame_compare.hpp"
#include "sim/analyze.hpp"

namespace hc::hil {

namespace p = hc::proto;
using std::chrono::milliseconds;

void configure_board(Session& s, const p::DeviceConfig& config) {
  s.set_mode(p::kModeIdle, true);
  s.set_config(config);
}

void start_lockstep(Session& s, const p::DeviceConfig& config) {
  configure_board(s, config);
  s.set_mode(p::kModeHilLockstep, true);
}

size_t frames_to_stream(const Stimulus& st, const HarnessOptions& o) {
  size_t n = st.blocks.size();
  if (o.mode == HilMode::Realtime && o.seconds > 0)
    n = static_cast<size_t>(std::llround(o.seconds * 1e6 / st.frame_period_us));
  if (o.max_frames > 0) n = std::min(n, o.max_frames);
  return n;
}

p::SamplesMsg stream_block(const Stimulus& st, size_t i) {
  p::SamplesMsg b = st.blocks[i % st.blocks.size()];
  b.h.frame_index = static_cast<uint32_t>(i);
  return b;
}

RealtimeFeed::RealtimeFeed(size_t total, size_t target, double transit_s)
    : total_(total), target_(target), transit_s_(transit_s) {
  sent_at_.reserve(total);
}

void RealtimeFeed::sent(double t) {
  if (sent_at_.size() < total_) sent_at_.push_back(t);
}

size_t RealtimeFeed::prefill() const {
  return std::min(target_, total_);
}

size_t RealtimeFeed::in_flight(const Frame& f) {
  if (!clock_known_) {
    clock_known_ = true;
    board_s_ = 1e-6 * f.board_us;
    min_offset_s_ = f.host_s - board_s_;
  } else {
    board_s_ += 1e-6 * static_cast<uint32_t>(f.board_us - last_us_);  // wraps after 71 min
  }
  last_us_ = f.board_us;
  min_offset_s_ = std::min(min_offset_s_, f.host_s - board_s_);
  const double cut = board_s_ + min_offset_s_ - transit_s_;  // the close on the host's clock
  // The FIFO holds the blocks after frame_index (none in an underrun frame); sent_at_ grows with
  // the index, so the blocks sent after the cut are a tail of it.
  const size_t n = sent_at_.size();
  size_t first = static_cast<size_t>(std::upper_bound(sent_at_.begin(), sent_at_.end(), cut) -
                                     sent_at_.begin());
  if (!f.underrun) first = std::max<size_t>(first, size_t{f.frame_index} + f.fifo_blocks + 1);
  return first < n ? n - first : 0;
}

RealtimeFeed::Decision RealtimeFeed::on_frame(const Frame& f) {
  Decision d;
  const size_t queued = f.underrun ? 0 : f.fifo_blocks;
  const size_t coming = in_flight(f);
  if (f.underrun) {
    d.drained = next() == total_ && coming == 0;
    d.starved = !d.drained;
  }
  if (queued + coming < target_) d.send = std::min(target_ - queued - coming, total_ - next());
  return d;
}

namespace {

// What the host's counters counted since `before` (they run for the whole session).
LinkCounters counters_since(const LinkCounters& now, const LinkCounters& before) {
  LinkCounters d = now;
  d.rx.ok -= before.rx.ok;
  d.rx.crc -= before.rx.crc;
  d.rx.truncated -= before.rx.truncated;
  d.rx.malformed -= before.rx.malformed;
  d.rx.oversized -= before.rx.oversized;
  d.rx.unknown_type -= before.rx.unknown_type;
  d.rx.bad_length -= before.rx.bad_length;
  d.board_seq_missing -= before.board_seq_missing;
  d.board_seq_gaps -= before.board_seq_gaps;
  d.board_seq_repeats -= before.board_seq_repeats;
  d.retries -= before.retries;
  d.naks -= before.naks;
  d.bytes_sent -= before.bytes_sent;
  d.bytes_received -= before.bytes_received;
  return d;
}

bool parse_frame_msg(const Message& m, p::FrameMsg* f) {
  return m.type == p::msg::kFrame &&
         p::parse_frame(m.payload.data(), static_cast<uint16_t>(m.payload.size()), f);
}

// Hands records to on_record in frame order once they can no longer change: `lag` blocks
// behind the newest one sent (a late FRAME can still take a timeout back until then).
struct RecordSink {
  SetResult& r;
  const HarnessOptions& o;
  size_t emitted = 0;
  void upto(size_t end) {
    end = std::min(end, r.records.size());
    for (; emitted < end; ++emitted) {
      const FrameRecord& rec = r.records[emitted];
      if (rec.received && !rec.exact && rec.recheck == FrameRecord::Recheck::None && !final_)
        return;  // not final until its block was run again
      if (o.on_record) o.on_record(rec);
    }
  }
  bool final_ = false;  // the re-runs are done: everything is final
};
constexpr size_t kRecordLag = 8;

// The user asked the run to stop (Ctrl-C): ends it like a link failure, reported as such.
struct Interrupted {};
void check_stop(const HarnessOptions& o) {
  if (o.should_stop && o.should_stop()) throw Interrupted{};
}

// The divergences of a received FRAME from its golden frame.
std::vector<Divergence> golden_divergences(const Stimulus& st, const FrameRecord& rec) {
  return compare_frame(rec.frame_index, st.golden, rec.frame_index % st.blocks.size(), rec.board);
}

// Lockstep: a window of blocks in flight; frames come back in order.
void run_lockstep(Session& s, const Stimulus& st, const HarnessOptions& o, SetResult& r,
                  LinkCounters& start, size_t total, RecordSink& sink) {
  s.set_mode(p::kModeHilLockstep, true);
  start = s.counters();  // the board's counters were reset with the mode: the host's from here
  std::deque<uint32_t> inflight;
  size_t next = 0, finalised = 0;
  std::vector<double> sent_at(total, 0.0);
  double max_rtt = 0.0;
  const auto wait_for = [&] {
    // Adaptive: four times the slowest round trip seen, within [20 ms, frame_timeout].
    const double ms =
        std::clamp(4000.0 * max_rtt, 20.0, static_cast<double>(o.frame_timeout.count()));
    return milliseconds(static_cast<int64_t>(ms));
  };
  const auto lose = [&](uint32_t idx, const char* why) {
    r.records[idx].received = false;
    r.records[idx].lost_reason = why;
  };
  const auto t_start = s.now_s();
  while (next < total || !inflight.empty()) {
    check_stop(o);
    while (inflight.size() < o.lockstep_in_flight && next < total) {
      sent_at[next] = s.now_s();
      s.send_samples(stream_block(st, next));
      ++r.link.blocks_sent;
      inflight.push_back(static_cast<uint32_t>(next++));
    }
    const auto m = s.receive(inflight.empty() ? milliseconds(0) : wait_for());
    if (!m) {
      if (inflight.empty()) continue;
      ++r.link.timeouts;
      lose(inflight.front(), "timeout");
      inflight.pop_front();
      ++finalised;
      continue;
    }
    p::FrameMsg f{};
    if (m->type == p::msg::kNak) {
      p::NakMsg n{};
      p::parse_nak(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &n);
      ++r.link.naks_other;
      r.notes.push_back("NAK: " + nak_text(n));
      continue;
    }
    if (!parse_frame_msg(*m, &f)) continue;
    const uint32_t idx = f.frame_index;
    if (idx >= total) {
      r.notes.push_back("FRAME with frame_index " + std::to_string(idx) + " for no block sent");
      continue;
    }
    const auto it = std::find(inflight.begin(), inflight.end(), idx);
    if (it == inflight.end()) {
      FrameRecord& rec = r.records[idx];
      if (!rec.received && rec.lost_reason == "timeout") {
        --r.link.timeouts;  // late, not lost: taken back
      } else {
        r.notes.push_back("duplicate FRAME for block " + std::to_string(idx));
        continue;
      }
    } else {
      for (auto j = inflight.begin(); j != it; ++j) {
        lose(*j, "no FRAME (block or frame lost on the link)");
        ++finalised;
      }
      inflight.erase(inflight.begin(), it + 1);
      ++finalised;
    }
    FrameRecord& rec = r.records[idx];
    rec.received = true;
    rec.lost_reason.clear();
    rec.board = f;
    rec.host_arrival_s = m->host_time_s;
    rec.exact = golden_divergences(st, rec).empty();
    max_rtt = std::max(max_rtt, m->host_time_s - sent_at[idx]);
    if (next > kRecordLag) sink.upto(next - kRecordLag);
    if (o.progress && (finalised % 50 == 0)) o.progress(finalised, total);
  }
  r.timing.wall_s = s.now_s() - t_start;
}

// Real time: prefill, then RealtimeFeed's blocks on every FRAME; the board's clock paces the run.
void run_realtime(Session& s, const Stimulus& st, const HarnessOptions& o, SetResult& r,
                  LinkCounters& start, size_t total, RecordSink& sink) {
  s.set_mode(p::kModeHilRealtime, true);
  start = s.counters();  // the board's counters were reset with the mode: the host's from here
  const size_t codes_per_block = std::max<size_t>(1, st.blocks[0].h.count);
  const size_t fifo_blocks = r.board.hello.fifo_capacity / codes_per_block;
  const size_t target =
      std::max<size_t>(1, std::min(o.prefill, fifo_blocks > 2 ? fifo_blocks - 2 : size_t{1}));
  RealtimeFeed feed(total, target, 3e-6 * st.frame_period_us);
  const auto send = [&](size_t n) {
    for (size_t k = 0; k < n; ++k) {
      feed.sent(s.now_s());
      s.send_samples(stream_block(st, feed.next() - 1));
      ++r.link.blocks_sent;
    }
  };
  send(feed.prefill());
  const auto t_start = s.now_s();
  const double stall_s = 1e-3 * static_cast<double>(o.stall_timeout.count());
  // The whole stream may take twice its length plus 10 s (a loaded host), never more.
  const double deadline = t_start + 2e-6 * st.frame_period_us * static_cast<double>(total) + 10.0;
  double last_progress = t_start;
  size_t got = 0;
  uint32_t last_index = 0;
  const auto fail = [&](const std::string& why) {
    r.link.failure = "real time: " + why + " after " + std::to_string(got) + " of " +
                     std::to_string(total) + " frames (" + std::to_string(feed.next()) +
                     " blocks sent, " + std::to_string(r.timing.underruns) + " underruns)";
  };
  while (true) {
    check_stop(o);
    const double now = s.now_s();
    if (now - last_progress > stall_s) {
      fail("no FRAME of a new block for " + std::to_string(o.stall_timeout.count()) + " ms");
      break;
    }
    if (now > deadline) {
      fail("the stream took longer than " + std::to_string(std::lround(deadline - t_start)) + " s");
      break;
    }
    const auto m = s.receive(o.frame_timeout);
    if (!m) {
      ++r.link.timeouts;
      fail("no FRAME for " + std::to_string(o.frame_timeout.count()) + " ms (board stopped?)");
      break;
    }
    p::FrameMsg f{};
    if (m->type == p::msg::kNak) {
      p::NakMsg n{};
      p::parse_nak(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &n);
      if (n.reason == p::kNakFifoFull)
        ++r.link.nak_fifo_full;
      else
        ++r.link.naks_other;
      r.notes.push_back("NAK: " + nak_text(n));
      continue;
    }
    if (!parse_frame_msg(*m, &f)) continue;
    const bool underrun = (f.frame_flags & p::kFrameUnderrun) != 0;
    const RealtimeFeed::Decision d = feed.on_frame(
        {f.frame_index, f.fifo_level / codes_per_block, underrun, f.timestamp_us, m->host_time_s});
    if (d.drained) {  // every block sent had its chance: the FIFO ran dry at the end
      ++r.link.frames_after_run;
      break;
    }
    if (d.starved) {
      ++r.timing.underruns;  // the FIFO ran dry while blocks were to come
      if (r.timing.underruns <= 20)
        r.notes.push_back("FIFO underrun in the frame after block " + std::to_string(last_index));
    }
    send(d.send);
    if (underrun) continue;
    const uint32_t idx = f.frame_index;
    if (idx >= total || r.records[idx].received) {
      r.notes.push_back("unexpected FRAME for block " + std::to_string(idx));
      continue;
    }
    FrameRecord& rec = r.records[idx];
    rec.received = true;
    rec.board = f;
    rec.host_arrival_s = m->host_time_s;
    rec.exact = golden_divergences(st, rec).empty();
    last_index = idx;
    last_progress = m->host_time_s;
    ++got;
    sink.upto(idx);
    if (o.progress && got % 50 == 0) o.progress(got, total);
    if (idx + 1 == total) break;  // the last block's FRAME: frames come in block order
  }
  if (r.timing.underruns > 20)
    r.notes.push_back(std::to_string(r.timing.underruns - 20) + " more FIFO underruns");
  r.timing.wall_s = s.now_s() - t_start;
  for (size_t i = 0; i < total; ++i)
    if (!r.records[i].received && r.records[i].lost_reason.empty())
      r.records[i].lost_reason = i < feed.next() ? "no FRAME" : "not sent (run ended)";
}

void check_bit_exact(SetResult& r, const Stimulus& st) {
  size_t heading_ignored = 0;
  r.link.frames_damaged_past_crc = 0;
  for (FrameRecord& rec : r.records) {
    if (!rec.received) continue;
    if (rec.recheck == FrameRecord::Recheck::NotReproduced) ++r.link.frames_damaged_past_crc;
    if (rec.board.frame_flags & p::kFrameHeadingIgnored) ++heading_ignored;
    ++r.frames_compared;
    const std::vector<Divergence> d = golden_divergences(st, rec);
    rec.exact = d.empty();
    add_divergences(r, d);
    if (rec.exact)
      ++r.frames_exact;
    else
      ++r.frames_mismatched;
  }
  if (heading_ignored > 0)
    r.notes.push_back(std::to_string(heading_ignored) +
                      " frames used the board's fixed heading, not the one their block carried "
                      "(FRAME flag 0x20: the board's heading_source is 0, docs/protocol.md §5)");
}

struct Moments {
  double mean = 0, std = 0, min = 0, max = 0;
  size_t n = 0;
};
Moments moments(const std::vector<double>& v) {
  Moments m;
  m.n = v.size();
  if (v.empty()) return m;
  m.min = *std::min_element(v.begin(), v.end());
  m.max = *std::max_element(v.begin(), v.end());
  double s = 0;
  for (double x : v) s += x;
  m.mean = s / static_cast<double>(v.size());
  double q = 0;
  for (double x : v) q += (x - m.mean) * (x - m.mean);
  m.std = v.size() > 1 ? std::sqrt(q / static_cast<double>(v.size() - 1)) : 0.0;
  return m;
}

void check_timing(SetResult& r, const Stimulus& st, const HarnessOptions& o) {
  const bool cycles_judged = r.mode == HilMode::Lockstep && o.lockstep_in_flight == 1;
  TimingResult& t = r.timing;
  t.cycles_judged = cycles_judged;
  if (!cycles_judged)
    r.notes.push_back(
        "timing: processing cycles include the interrupts that hit each frame "
        "(reported, not judged against the budget)");
  t.cycles_budget = o.cycles_budget;
  t.period_tolerance_pct = o.period_tolerance_pct;
  std::vector<double> board_dt, host_dt;
  uint64_t cycles_sum = 0;
  size_t frames = 0;
  const FrameRecord* prev = nullptr;
  for (const FrameRecord& rec : r.records) {
    if (!rec.received) {
      prev = nullptr;
      continue;
    }
    ++frames;
    cycles_sum += rec.board.cycles;
    t.cycles_max = std::max(t.cycles_max, rec.board.cycles);
    t.underrun_counter = std::max<uint32_t>(t.underrun_counter, rec.board.fifo_underruns);
    if (prev && rec.frame_index == prev->frame_index + 1) {
      // The board's clock is the interval of two consecutive frames with no underrun frame
      // between (the FRAME's saturating underrun counter unchanged and below its limit): an
      // underrun frame is a slot of the schedule the host left empty, not a slower clock.
      const bool underrun_between = rec.board.fifo_underruns != prev->board.fifo_underruns ||
                                    rec.board.fifo_underruns == UINT16_MAX;
      if (underrun_between && r.mode == HilMode::Realtime) {
        ++t.periods_excluded;
      } else {
        board_dt.push_back(static_cast<double>(
            static_cast<uint32_t>(rec.board.timestamp_us - prev->board.timestamp_us)));
        host_dt.push_back(1e6 * (rec.host_arrival_s - prev->host_arrival_s));
      }
    }
    prev = &rec;
  }
  t.cycles_mean = frames ? static_cast<double>(cycles_sum) / static_cast<double>(frames) : 0.0;
  t.cycles_ok = t.cycles_max <= t.cycles_budget || !cycles_judged;
  t.frames_per_wall_s = t.wall_s > 0 ? static_cast<double>(frames) / t.wall_s : 0.0;
  const Moments b = moments(board_dt), h = moments(host_dt);
  t.periods = b.n;
  t.period_mean_us = b.mean;
  t.period_std_us = b.std;
  t.period_min_us = b.min;
  t.period_max_us = b.max;
  if (r.mode == HilMode::Realtime || r.mode == HilMode::Analog) {
    t.period_checked = true;
    t.period_error_pct = b.n ? 100.0 * (b.mean - st.frame_period_us) / st.frame_period_us : 0.0;
    t.period_ok = b.n > 0 && std::fabs(t.period_error_pct) <= t.period_tolerance_pct;
    t.host_jitter_std_us = h.std;
    double worst = 0;
    for (double d : host_dt) worst = std::max(worst, std::fabs(d - st.frame_period_us));
    t.host_jitter_max_us = worst;
  }
  t.underrun_ok = t.underruns == 0;
}

void check_accuracy(SetResult& r, const Stimulus& st) {
  AccuracyResult& a = r.accuracy;
  a.carrier = st.accuracy_carrier;
  a.budget_mm = st.budget_mm;
  if (st.paper_sigma_mm) {
    a.paper_sigma_x_mm = (*st.paper_sigma_mm)[0];
    a.paper_sigma_y_mm = (*st.paper_sigma_mm)[1];
  }
  // The statistics are exactly `hypercube analyze`'s on the same tables.
  vec::Table frames, truth;
  board_frame_tables(r.records, st, &frames, &truth);
  try {
    const sim::Track track = sim::vector_set_track(frames, truth, st.setup, a.carrier);
    a.frames_used = track.used();
    a.frames_excluded = track.excluded;
    if (track.used() < 2) {
      a.available = false;
      r.notes.push_back("accuracy: carrier " + std::to_string(a.carrier) +
                        " has fewer than 2 valid frames");
      return;
    }
    const sim::TrackStats ts = sim::analyze_track(track);
    a.available = true;
    a.bias_x_mm = 1e3 * ts.x.bias;
    a.bias_y_mm = 1e3 * ts.y.bias;
    a.sigma_x_mm = 1e3 * ts.x.sigma;
    a.sigma_y_mm = 1e3 * ts.y.sigma;
    a.mean_mm = 1e3 * ts.mean_error;
    a.p95_mm = 1e3 * ts.p95_error;
    a.max_mm = 1e3 * ts.max_error;
    a.t_s = track.t_s;
    a.x_m = track.x_m;
    a.y_m = track.y_m;
    a.x_ref_m = track.x_ref_m;
    a.y_ref_m = track.y_ref_m;
    a.ok = !a.budget_mm || a.p95_mm <= *a.budget_mm;
  } catch (const std::exception& e) {
    a.available = false;
    r.notes.push_back(std::string("accuracy not computed: ") + e.what());
  }
}

void check_link(SetResult& r, const HarnessOptions& o) {
  LinkResult& l = r.link;
  l.fault_injection = o.fault_injection;
  l.frames_received = 0;
  for (const FrameRecord& rec : r.records)
    if (rec.received) ++l.frames_received;
  l.frames_lost = l.blocks_sent - l.frames_received;
  bool consistent = false;
  if (l.board_status) {
    const p::StatusMsg& s = *l.board_status;
    // Blocks the board never got, and block FRAMEs it sent that never arrived (its underrun
    // FRAMEs carry no block: they are not frames of the stream, heard or not).
    const uint32_t lost_in =
        l.blocks_sent > s.blocks_received ? l.blocks_sent - s.blocks_received : 0;
    const uint32_t block_frames_sent =
        s.frames_sent > s.fifo_underruns ? s.frames_sent - s.fifo_underruns : 0;
    const uint32_t lost_out =
        block_frames_sent > l.frames_received ? block_frames_sent - l.frames_received : 0;
    const uint32_t board_rx_errors = s.rx_crc + s.rx_truncated + s.rx_malformed + s.rx_oversized +
                                     s.rx_unknown_type + s.rx_bad_length;
    // Loss by loss, on this set's counters only (the board's reset at the stream's start, the
    // host's counted from then): a block the board never got is covered by one missing index
    // of its gap counter, or, past the last block it got (no later index to show the gap), by
    // one of its receive errors; a FRAME the host never got by one missing board seq number.
    // Blocks the board dropped with its FIFO full are counted by the board itself.
    const uint32_t by_gap = std::min(lost_in, s.block_gaps);
    const uint32_t in_covered = by_gap + std::min(lost_in - by_gap, board_rx_errors);
    const uint32_t out_covered = std::min(lost_out, l.host.board_seq_missing);
    const uint32_t dropped = s.fifo_overflows;
    const uint32_t explained = in_covered + out_covered + dropped;
    consistent = lost_in + lost_out + dropped == l.frames_lost;
    l.frames_lost_accounted = std::min(l.frames_lost, explained);
    if (!consistent)
      r.notes.push_back("link: the board's counters give " + std::to_string(lost_in + lost_out) +
                        " losses for " + std::to_string(l.frames_lost) + " frames lost");
    r.notes.push_back(
        "link: " + std::to_string(lost_in) + " blocks not received by the board (" +
        std::to_string(in_covered) + " covered by its gap and receive-error counts), " +
        std::to_string(lost_out) + " board frames not received by the host (" +
        std::to_string(out_covered) + " covered by missing seq numbers)" +
        (dropped ? ", " + std::to_string(dropped) + " blocks dropped, FIFO full" : std::string()));
  }
  if (l.frames_damaged_past_crc > 0)
    r.notes.push_back("link: " + std::to_string(l.frames_damaged_past_crc) +
                      " FRAMEs damaged past the CRC-16 (their blocks' re-runs gave the golden "
                      "frames)");
  if (!l.failure.empty())
    l.ok = false;
  else if (!o.fault_injection)
    l.ok = l.frames_lost == 0 && l.naks_other == 0 && l.nak_fifo_full == 0 &&
           l.frames_damaged_past_crc == 0;
  else
    l.ok = l.board_status.has_value() && consistent && l.frames_lost_accounted == l.frames_lost &&
           l.frames_received > 0;
}

}  // namespace

void board_frame_tables(const std::vector<FrameRecord>& records, const Stimulus& st,
                        vec::Table* frames_out, vec::Table* truth_out) {
  vec::Table& frames = *frames_out;
  vec::Table& truth = *truth_out;
  frames = {};
  truth = {};
  frames.columns = sim::frames_columns();
  truth.columns = st.truth.columns;
  const size_t n = st.blocks.size();
  const size_t g_locked[2] = {sim::frames_col(0, "locked"), sim::frames_col(1, "locked")};
  for (const FrameRecord& rec : records) {
    if (!rec.received) continue;
    const size_t g = rec.frame_index % n;
    std::vector<int64_t> row(frames.columns.size(), 0);
    row[st.golden.col("frame")] = rec.frame_index;
    put_compared_fields(rec.board, row);  // the board's numbers where it has them
    for (int k = 0; k < fw::kCarriers; ++k) {
      row[g_locked[k]] = st.golden.at(g, g_locked[k]);
      row[sim::frames_col(k, "xs_um")] = st.golden.at(g, sim::frames_col(k, "xs_um"));
      row[sim::frames_col(k, "ys_um")] = st.golden.at(g, sim::frames_col(k, "ys_um"));
    }
    frames.data.insert(frames.data.end(), row.begin(), row.end());
    for (size_t c = 0; c < truth.columns.size(); ++c) {
      // truth's own frame column follows the stream's frame number; time advances with it
      int64_t v = st.truth.at(g, c);
      if (truth.columns[c] == "frame") v = rec.frame_index;
      if (truth.columns[c] == "t_us")
        v += static_cast<int64_t>(
            std::llround(static_cast<double>(rec.frame_index - g) * st.frame_period_us));
      truth.data.push_back(v);
    }
  }
}

void evaluate(SetResult& r, const Stimulus& st, const HarnessOptions& o) {
  // Analog mode's bit-exact check is its own (board frames against the host core on the traced
  // codes, hil/analog.hpp): its counts are kept.
  if (r.mode != HilMode::Analog) {
    r.frames_compared = r.frames_exact = r.frames_mismatched = 0;
    r.divergences.clear();
    check_bit_exact(r, st);
  }
  check_timing(r, st, o);
  check_accuracy(r, st);
  check_link(r, o);
  if (!r.link.ok)
    r.verdict = Verdict::Link;
  else if (r.frames_mismatched > 0 || (r.mode == HilMode::Analog &&
                                       (r.frames_compared > r.frames_exact || !r.analog.codes_ok)))
    r.verdict = Verdict::Mismatch;
  else if (!r.timing.cycles_ok || !r.timing.underrun_ok ||
           (r.timing.period_checked && !r.timing.period_ok))
    r.verdict = Verdict::Timing;
  else if (!r.accuracy.ok)
    r.verdict = Verdict::Accuracy;
  else
    r.verdict = Verdict::Pass;
}

namespace {

// Runs the block of every FRAME that differed from its golden frame again, in lockstep (the
// board's counters are not reset: the stream's STATUS was taken), up to kRecheckAttempts times
// until a FRAME comes back, and records whether the difference reproduced.
constexpr int kRecheckAttempts = 5;
constexpr size_t kRecheckMax = 100;  // frames re-run per set; the rest stay unconfirmed

void recheck_mismatches(Session& s, const Stimulus& st, const HarnessOptions& o, SetResult& r) {
  std::vector<size_t> todo;
  for (size_t i = 0; i < r.records.size(); ++i)
    if (r.records[i].received && !r.records[i].exact) todo.push_back(i);
  if (todo.empty()) return;
  s.set_mode(p::kModeHilLockstep, false);
  size_t reproduced = 0, damaged = 0, silent = 0;
  for (size_t k = 0; k < todo.size() && k < kRecheckMax; ++k) {
    FrameRecord& rec = r.records[todo[k]];
    rec.recheck = FrameRecord::Recheck::NoAnswer;
    for (int a = 0; a < kRecheckAttempts; ++a) {
      check_stop(o);
      const auto f = s.exchange(stream_block(st, rec.frame_index), o.frame_timeout);
      if (!f) continue;
      FrameRecord again = rec;
      again.board = *f;
      if (golden_divergences(st, again).empty()) {
        const std::vector<Divergence> d = golden_divergences(st, rec);
        const std::string first = d.empty()
                                      ? std::string()
                                      : d[0].field + " expected " + std::to_string(d[0].expected) +
                                            " got " + std::to_string(d[0].got);
        r.notes.push_back("frame " + std::to_string(rec.frame_index) +
                          " differed from its golden frame (" + first +
                          ") but the re-run of its block gave the golden frame: damaged on the "
                          "link past the CRC-16");
        rec.board = *f;
        rec.exact = true;
        rec.recheck = FrameRecord::Recheck::NotReproduced;
        ++damaged;
      } else {
        rec.recheck = FrameRecord::Recheck::Reproduced;
        ++reproduced;
      }
      break;
    }
    if (rec.recheck == FrameRecord::Recheck::NoAnswer) ++silent;
  }
  s.set_mode(p::kModeIdle, false);
  r.notes.push_back(
      "bit-exact: " + std::to_string(todo.size()) +
      " frames differed; their blocks run again in lockstep: " + std::to_string(reproduced) +
      " reproduced (mismatch), " + std::to_string(damaged) +
      " gave the golden frame (damaged on the link), " + std::to_string(silent) +
      " without an answer" +
      (todo.size() > kRecheckMax ? ", " + std::to_string(todo.size() - kRecheckMax) + " not re-run"
                                 : std::string()));
}

}  // namespace

SetResult run_set(Session& session, const BoardInfo& board, const Stimulus& st,
                  const HarnessOptions& o) {
  SetResult r;
  r.name = st.name;
  r.dir = st.dir;
  r.mode = o.mode;
  r.port = session.port();
  r.board = board;
  const size_t total = frames_to_stream(st, o);
  r.records.resize(total);
  for (size_t i = 0; i < total; ++i) r.records[i].frame_index = static_cast<uint32_t>(i);
  RecordSink sink{r, o};
  // This set's own link: the host's counters from its stream on (the board's are reset then).
  LinkCounters start = session.counters();
  try {
    configure_board(session, st.config);
    if (o.mode == HilMode::Realtime)
      run_realtime(session, st, o, r, start, total, sink);
    else
      run_lockstep(session, st, o, r, start, total, sink);
    // Stop the board's clock first, so that STATUS counts every FRAME it will send; the FIFO's
    // drain frames that came meanwhile are counted, not lost.
    session.set_mode(p::kModeIdle, false);
    session.poll();
    while (const auto m = session.receive(std::chrono::milliseconds(0))) {
      p::FrameMsg f{};
      if (!parse_frame_msg(*m, &f)) continue;
      FrameRecord* late = f.frame_index < total && !(f.frame_flags & p::kFrameUnderrun)
                              ? &r.records[f.frame_index]
                              : nullptr;
      if (late && !late->received) {  // a block's FRAME behind the drain's first: not lost
        late->received = true;
        late->lost_reason.clear();
        late->board = f;
        late->host_arrival_s = m->host_time_s;
        late->exact = golden_divergences(st, *late).empty();
      } else {
        ++r.link.frames_after_run;
      }
    }
    r.link.board_status = session.get_status();
    r.link.host = counters_since(session.counters(), start);  // before the re-runs
    recheck_mismatches(session, st, o, r);
  } catch (const Interrupted&) {
    r.link.failure = "interrupted (Ctrl-C): the run is incomplete";
    try {
      session.set_mode(p::kModeIdle, false);
    } catch (const SessionError&) {
    }
  } catch (const SessionError& e) {
    r.link.failure = e.what();
    r.link.disconnected = e.kind() == SessionErrorKind::Closed;
  }
  if (!r.link.failure.empty()) {
    for (FrameRecord& rec : r.records)
      if (!rec.received && rec.lost_reason.empty())
        rec.lost_reason = "run ended: " + r.link.failure;
  }
  sink.final_ = true;
  sink.upto(total);
  if (!r.link.board_status) r.link.host = counters_since(session.counters(), start);
  evaluate(r, st, o);
  r.complete = r.link.failure.empty();
  return r;
}

}  // namespace hc::hil
