#include "hil/analog.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <sstream>

#include "firmware/core/schedule.hpp"
#include "hil/frame_compare.hpp"
#include "sim/frames.hpp"

namespace hc::hil {

namespace p = hc::proto;

namespace {

constexpr uint32_t kPerFrame = fw::kConversionsPerFrame;  // 60

int64_t json_int(const nlohmann::json& j, std::initializer_list<const char*> path,
                 const std::string& where) {
  const nlohmann::json* v = &j;
  std::string name;
  for (const char* k : path) {
    name += name.empty() ? k : std::string(".") + k;
    if (!v->is_object() || !v->contains(k))
      throw AnalogError(where + ": the manifest has no " + name);
    v = &(*v)[k];
  }
  if (!v->is_number_integer())
    throw AnalogError(where + ": manifest " + name + " is not an integer");
  return v->get<int64_t>();
}

// Conversion (frame, index) of a traced read, from the cycle of the slot interrupt that read it.
struct Slotting {
  uint64_t trigger = 0, lead = 0;
  uint32_t slot_cycles = 2000;
  // False if the read is not at a slot interrupt that reads a conversion.
  bool conversion_of(uint64_t cycle, uint32_t* frame, uint8_t* index) const {
    if (cycle + slot_cycles / 2 < trigger + lead) return false;
    const uint64_t j = (cycle + slot_cycles / 2 - trigger - lead) / slot_cycles;  // ISR's slot
    const uint64_t pos = j % fw::kSlotsPerRound;
    uint64_t start = 0;  // the slot the conversion was started in
    if (pos >= 1 && pos <= fw::kChannels - 1u)
      start = j - 1;
    else if (pos == 0 && j >= fw::kSlotsPerRound)
      start = j - 3;  // slot 5 of the previous round (no interrupts in slots 6, 7)
    else
      return false;
    *frame = static_cast<uint32_t>(start / fw::kSlotsPerFrame);
    *index = fw::slot_conversion(static_cast<uint8_t>(start % fw::kSlotsPerFrame));
    return true;
  }
};

}  // namespace

uint32_t mv_from_q27(int32_t v_q27) {
  if (v_q27 <= 0) return 0;
  return static_cast<uint32_t>((static_cast<int64_t>(v_q27) * 1000 + (int64_t{1} << 26)) >> 27);
}

uint16_t device_adc_code(uint32_t millivolts, uint32_t vref_mv) {
  const uint64_t c = static_cast<uint64_t>(millivolts) * 1024u / vref_mv;
  return static_cast<uint16_t>(c > 1023u ? 1023u : c);
}

AnalogSchedule analog_schedule(const std::string& set_name, const p::DeviceConfig& config,
                               const sim::FirmwareSetup& setup, const vec::Table& lockin,
                               const vec::Table& adc, const vec::Table& pll,
                               const vec::Table& frames, const nlohmann::json& manifest,
                               const AnalogOptions& options, uint32_t vref_mv) {
  (void)setup;
  const std::string& w = set_name;
  AnalogSchedule s;
  s.vref_mv = vref_mv;
  // Rates and schedule: the firmware's fixed one (125 us slots of 50 samples, 8 slots a round,
  // channels 0..5 then two idle, 10 rounds), on a 16 MHz clock that is a whole number of cycles
  // per sample.
  const int64_t fs = json_int(manifest, {"rates", "fs_hz"}, w);
  const int64_t frame_samples = json_int(manifest, {"rates", "frame_samples"}, w);
  const int64_t f_cpu = json_int(manifest, {"chain", "schedule", "f_cpu_hz"}, w);
  const int64_t slot_samples = json_int(manifest, {"chain", "schedule", "slot_samples"}, w);
  if (fs <= 0 || f_cpu % fs != 0)
    throw AnalogError(w + ": f_cpu " + std::to_string(f_cpu) +
                      " Hz is not a whole multiple of fs " + std::to_string(fs) +
                      " Hz: the samples cannot be placed on the emulated clock");
  s.cycles_per_sample = static_cast<uint32_t>(f_cpu / fs);
  if (s.cycles_per_sample * slot_samples != fw::kSlotCycles ||
      frame_samples != slot_samples * fw::kSlotsPerFrame)
    throw AnalogError(w + ": its ADC schedule (" + std::to_string(slot_samples) +
                      " samples a slot, " + std::to_string(frame_samples) +
                      " a frame) is not the firmware's (2000-cycle slots, 80 a frame)");
  s.frame_cycles = static_cast<uint32_t>(frame_samples) * s.cycles_per_sample;
  s.lead_cycles = fw::kSlotCycles;
  if (!manifest.contains("chain") || !manifest["chain"].contains("adc") ||
      !manifest["chain"]["adc"].contains("vref_v") ||
      !manifest["chain"]["adc"]["vref_v"].is_number())
    throw AnalogError(w + ": the manifest has no chain.adc.vref_v");
  const double vref_v = manifest["chain"]["adc"]["vref_v"].get<double>();
  if (std::llround(vref_v * 1000.0) != vref_mv)
    throw AnalogError(w + ": the set's ADC reference is " + std::to_string(vref_v) +
                      " V but the virtual board's AVcc (the firmware's reference) is " +
                      std::to_string(vref_mv) + " mV: run the board with avcc_mv = Vref");

  const uint32_t total = static_cast<uint32_t>(frames.rows());
  if (options.first_frame >= total)
    throw AnalogError(w + ": first frame " + std::to_string(options.first_frame) +
                      " is past its last frame " + std::to_string(total ? total - 1 : 0));
  s.first_frame = options.first_frame;
  s.frames =
      options.frames ? std::min(options.frames, total - s.first_frame) : total - s.first_frame;
  if (lockin.rows() != static_cast<size_t>(total) * kPerFrame || adc.rows() != lockin.rows())
    throw AnalogError(w + ": lockin.csv has " + std::to_string(lockin.rows()) +
                      " rows and adc.csv " + std::to_string(adc.rows()) + " for " +
                      std::to_string(total) + " frames of " + std::to_string(kPerFrame) +
                      " conversions (the firmware's schedule)");
  if (pll.rows() != static_cast<size_t>(total) * fw::kCarriers)
    throw AnalogError(w + ": pll.csv has " + std::to_string(pll.rows()) + " rows for " +
                      std::to_string(total) + " frames of two carriers");

  const size_t l_frame = lockin.col("frame"), l_sample = lockin.col("sample"),
               l_channel = lockin.col("channel"), l_v = lockin.col("v_q27");
  const size_t a_code = adc.col("code"), a_sample = adc.col("sample");
  s.conversions.reserve(static_cast<size_t>(s.frames) * kPerFrame);
  for (uint32_t n = 0; n < s.frames; ++n) {
    const uint32_t f = s.first_frame + n;
    for (uint8_t i = 0; i < kPerFrame; ++i) {
      const size_t r = static_cast<size_t>(f) * kPerFrame + i;
      const int64_t sample = lockin.at(r, l_sample);
      const uint8_t channel = fw::conversion_channel(i);
      if (lockin.at(r, l_frame) != f || lockin.at(r, l_channel) != channel ||
          adc.at(r, a_sample) != sample || sample < 0 || sample >= frame_samples)
        throw AnalogError(w + ": lockin.csv row " + std::to_string(r + 2) + " is frame " +
                          std::to_string(lockin.at(r, l_frame)) + " channel " +
                          std::to_string(lockin.at(r, l_channel)) + " sample " +
                          std::to_string(sample) + "; the firmware's schedule expects frame " +
                          std::to_string(f) + " channel " + std::to_string(channel) +
                          " at adc.csv's sample");
      AnalogConversion c;
      c.frame = f;
      c.index = i;
      c.channel = channel;
      c.input = static_cast<uint8_t>(config.adc_input[c.channel] & 0x0Fu);
      c.sample = static_cast<uint32_t>(sample);
      c.v_q27 = static_cast<int32_t>(lockin.at(r, l_v));
      c.golden = static_cast<uint16_t>(adc.at(r, a_code));
      if (options.source == AnalogSource::GoldenCode) {
        c.mv = simavr_mv_for_code(c.golden, vref_mv);
      } else {
        if (c.v_q27 < 0) ++s.clamped_negative;
        c.mv = mv_from_q27(c.v_q27);
      }
      c.cycle = s.lead_cycles + static_cast<uint64_t>(n) * s.frame_cycles +
                static_cast<uint64_t>(c.sample) * s.cycles_per_sample;
      s.conversions.push_back(c);
      s.adc.push_back(AdcEvent{c.cycle, c.input, c.mv});
    }
  }

  // Lock lines: pll.csv's `locked` of frame f from the middle of frame f on (4.5 ms in: half
  // a round away from the lock samples, which come at the round starts).
  const size_t p_frame = pll.col("frame"), p_carrier = pll.col("carrier"),
               p_locked = pll.col("locked");
  auto pll_locked = [&](uint32_t f, int k) {
    const size_t r = static_cast<size_t>(f) * fw::kCarriers + static_cast<size_t>(k);
    if (pll.at(r, p_frame) != f || pll.at(r, p_carrier) != k)
      throw AnalogError(w + ": pll.csv row " + std::to_string(r + 2) + " is not frame " +
                        std::to_string(f) + " carrier " + std::to_string(k));
    return pll.at(r, p_locked) != 0;
  };
  const uint64_t round_cycles = static_cast<uint64_t>(fw::kSlotsPerRound) * fw::kSlotCycles;
  const uint64_t change = round_cycles * (fw::kRoundsPerFrame / 2) - round_cycles / 2;
  s.lock_bits.assign(s.frames, 0);
  for (int k = 0; k < fw::kCarriers; ++k) {
    const uint8_t pin = config.lock_pin[k];
    const bool none = pin == p::kLockPinNone;
    const bool high_is_locked = (config.lock_active_high >> k) & 1u;
    bool prev = s.first_frame > 0 && pll_locked(s.first_frame - 1, k);
    if (!none) s.pins.push_back(PinEvent{0, pin, prev == high_is_locked});
    for (uint32_t n = 0; n < s.frames; ++n) {
      const bool cur = pll_locked(s.first_frame + n, k);
      if (!none)
        s.pins.push_back(
            PinEvent{s.lead_cycles + static_cast<uint64_t>(n) * s.frame_cycles + change, pin,
                     cur == high_is_locked});
      if (none || (prev && cur)) s.lock_bits[n] = static_cast<uint8_t>(s.lock_bits[n] | (1u << k));
      prev = cur;
    }
  }
  std::stable_sort(s.pins.begin(), s.pins.end(),
                   [](const PinEvent& a, const PinEvent& b) { return a.cycle < b.cycle; });

  const size_t g_heading = frames.col("heading_turns");
  s.heading_turns.resize(s.frames);
  for (uint32_t n = 0; n < s.frames; ++n) {
    s.heading_turns[n] = static_cast<uint32_t>(frames.at(s.first_frame + n, g_heading));
    if (s.heading_turns[n] != s.heading_turns[0]) s.heading_fixed = false;
  }
  return s;
}

namespace {

// One set in analog mode, step by step: configure() the board, arm() the injection, collect()
// the frames, then assign_trace() and compare() what came back. The checks and the verdict are
// the harness's evaluate() (analog_evaluate below).
class AnalogRun {
 public:
  using clock = std::chrono::steady_clock;

  AnalogRun(VBoard& board, Session& session, const Stimulus& st, SetResult& r,
            const AnalogProgress& progress, const AnalogOptions& options)
      : board_(board), session_(session), st_(st), r_(r), progress_(progress), options_(options) {}

  // The schedule from the set's streams, and SET_CONFIG: the set's calibration and map, the
  // heading fixed or from HEADING messages.
  void configure() {
    r_.name = st_.name;
    r_.dir = st_.dir;
    r_.mode = HilMode::Analog;
    r_.port = session_.port();
    r_.complete = false;
    wall0_ = clock::now();
    {
      vec::Table lockin, adc, pll;
      nlohmann::json manifest;
      try {
        const vec::VectorSet set(st_.dir);
        lockin = set.load("lockin");
        adc = set.load("adc");
        pll = set.load("pll");
        manifest = set.manifest();
      } catch (const vec::VectorSetError& e) {
        throw AnalogError(st_.dir +
                          ": analog mode needs lockin.csv, adc.csv and pll.csv: " + e.what());
      }
      sched_ = analog_schedule(st_.dir, st_.config, st_.setup, lockin, adc, pll, st_.golden,
                               manifest, options_, board_.config().avcc_mv);
    }
    n_frames_ = sched_.frames;
    p::DeviceConfig cfg = st_.config;
    cfg.heading_source = sched_.heading_fixed ? p::kHeadingFixed : p::kHeadingFromHost;
    cfg.heading_fixed_turns = sched_.heading_fixed ? sched_.heading_turns[0] : 0;
    cfg.boot_mode = p::kModeIdle;
    session_.set_mode(p::kModeIdle, false);
    session_.set_config(cfg);
  }

  // The injection armed on the Timer1 start, the trace on, the first heading (and hold) in
  // place, SET_MODE live.
  void arm() {
    board_.set_adc_trace(false);
    (void)board_.drain_adc_trace();
    dropped0_ = board_.adc_trace_dropped();
    board_.schedule_at_trigger(kTimer1StartTrigger, sched_.adc, sched_.pins);
    if (!sched_.heading_fixed) session_.send_heading(sched_.heading_turns[0]);
    board_.set_adc_trace(true);
    hold_ = !sched_.heading_fixed && options_.hold_for_heading;
    holds0_ = board_.hold_count();
    if (hold_) board_.hold_after_trigger(heading_deadline(1));
    cycle_at_start_ = board_.cycles();
    session_.set_mode(p::kModeLive, true);
  }

  // Frames 0..n_frames-1 (HEADING of frame n+1 as soon as frame n is in), then SET_MODE idle,
  // the ADC trace and the board's STATUS.
  void collect() {
    const double emulated_s =
        static_cast<double>(n_frames_) * sched_.frame_cycles / board_.frequency_hz();
    const auto timeout = std::chrono::milliseconds(
        options_.timeout_ms ? options_.timeout_ms
                            : static_cast<uint32_t>(30000 + 2000 * emulated_s));
    const auto deadline = clock::now() + timeout;
    while (got_.size() < n_frames_ && clock::now() < deadline &&
           !(options_.should_stop && options_.should_stop())) {
      auto m = session_.receive(std::chrono::milliseconds(200));
      if (!m) {
        if (!board_.running()) break;
        // Held with no FRAME coming: the one that would move the hold on was lost. Send the
        // next heading anyway (counted), so the run goes on.
        if (hold_ && board_.held()) {
          ++holds_forced_;
          advance(hold_frame_);
        }
        continue;
      }
      if (m->type != p::msg::kFrame) continue;
      p::FrameMsg f{};
      if (!p::parse_frame(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &f))
        continue;
      if (f.frame_index >= n_frames_ || got_.count(f.frame_index)) {
        ++frames_other_;
        continue;
      }
      got_[f.frame_index] = {f, m->host_time_s};
      if (options_.on_frame) options_.on_frame(f, m->host_time_s);
      if (hold_)
        advance(f.frame_index + 1);
      else if (!sched_.heading_fixed && f.frame_index + 1 < n_frames_)
        session_.send_heading(sched_.heading_turns[f.frame_index + 1]);
      if (progress_) progress_(static_cast<uint32_t>(got_.size()), n_frames_);
    }
    board_.release_hold();  // before SET_MODE idle: a held board could not answer it
    session_.set_mode(p::kModeIdle, false);
    holds_ = board_.hold_count() - holds0_;
    board_.set_adc_trace(false);
    trace_ = board_.drain_adc_trace();
    trace_dropped_ = board_.adc_trace_dropped() - dropped0_;
    try {
      r_.link.board_status = session_.get_status();
    } catch (const SessionError&) {
      // The status is informative; a link failure here is reported by the counters.
    }
    trigger_ = board_.trigger_cycle();
    r_.timing.wall_s = std::chrono::duration<double>(clock::now() - wall0_).count();
    r_.link.host = session_.counters();
  }

  // Each traced read to its conversion (by the slot interrupt that read it), and the codes
  // against the injected millivolts.
  void assign_trace() {
    AnalogResult& a = r_.analog;
    a = AnalogResult{};
    a.ran = true;
    const size_t n_conv = static_cast<size_t>(n_frames_) * kPerFrame;
    traced_.assign(n_conv, -1);
    if (trigger_ && *trigger_ >= cycle_at_start_) {
      const Slotting sl{*trigger_, sched_.lead_cycles, fw::kSlotCycles};
      for (size_t t = 0; t < trace_.size(); ++t) {
        uint32_t frame = 0;
        uint8_t index = 0;
        if (trace_[t].cycle < *trigger_ || !sl.conversion_of(trace_[t].cycle, &frame, &index)) {
          ++unassigned_;
          continue;
        }
        if (frame >= n_frames_) continue;  // after the set's part: the board ran on until idle
        const size_t c = static_cast<size_t>(frame) * kPerFrame + index;
        if (traced_[c] >= 0) {
          ++duplicates_;
          continue;
        }
        traced_[c] = static_cast<int>(t);
      }
    }
    // Where the reads fell: cycles after the compare match of the slot that read them, and how
    // long after its injection each conversion was read.
    for (size_t c = 0; c < n_conv; ++c) {
      if (traced_[c] < 0) continue;
      const AnalogConversion& sc = sched_.conversions[c];
      const AdcRead& rd = trace_[static_cast<size_t>(traced_[c])];
      ++a.conversions;
      const uint64_t rel = rd.cycle - *trigger_;
      const uint64_t slot_start =
          sched_.lead_cycles +
          (rel + fw::kSlotCycles / 2 - sched_.lead_cycles) / fw::kSlotCycles * fw::kSlotCycles;
      read_lat_min_ = std::min(read_lat_min_, rel - slot_start);
      read_lat_max_ = std::max(read_lat_max_, rel - slot_start);
      if (rel >= sc.cycle) {
        lead_min_ = std::min(lead_min_, rel - sc.cycle);
        lead_max_ = std::max(lead_max_, rel - sc.cycle);
      }
      if (rd.input != sc.input) ++wrong_input_;
      if (rd.millivolts != sc.mv) ++misaligned_;
      if (rd.code == simavr_adc_code(sc.mv, sched_.vref_mv)) ++a.codes_equal_simavr_model;
      const uint16_t dev = device_adc_code(sc.mv, sched_.vref_mv);
      if (rd.code == dev) ++a.codes_equal_device_model;
      a.max_abs_diff_device_lsb =
          std::max(a.max_abs_diff_device_lsb, std::abs(int{rd.code} - int{dev}));
      if (rd.code == sc.golden) ++equal_golden_;
      max_golden_diff_ = std::max(max_golden_diff_, std::abs(int{rd.code} - int{sc.golden}));
    }
    a.codes_ok = a.conversions == n_conv && a.codes_equal_simavr_model == a.conversions &&
                 misaligned_ == 0 && wrong_input_ == 0 && duplicates_ == 0;
  }

  // The board's frames against the host core on the traced codes (bit-exact), and against the
  // golden frame (the set's ADC model: exact only with source GoldenCode).
  void compare() {
    r_.records.clear();
    r_.divergences.clear();
    r_.frames_compared = r_.frames_exact = r_.frames_mismatched = 0;
    for (uint32_t n = 0; n < n_frames_; ++n) {
      FrameRecord rec;
      rec.frame_index = sched_.first_frame + n;
      const auto it = got_.find(n);
      if (it == got_.end()) {
        rec.lost_reason = board_.running() ? "timeout" : "board stopped";
        r_.records.push_back(rec);
        continue;
      }
      rec.received = true;
      rec.board = it->second.first;
      rec.host_arrival_s = it->second.second;
      const p::FrameMsg& bf = rec.board;
      if (bf.heading_turns == sched_.heading_turns[n]) ++heading_as_set_;
      std::vector<ChainConversion> conv;
      conv.reserve(kPerFrame);
      for (uint32_t i = 0; i < kPerFrame; ++i) {
        const size_t c = static_cast<size_t>(n) * kPerFrame + i;
        if (traced_[c] < 0) break;
        const AnalogConversion& sc = sched_.conversions[c];
        conv.push_back(ChainConversion{sc.sample, sc.channel,
                                       trace_[static_cast<size_t>(traced_[c])].code, sc.v_q27});
      }
      ++r_.frames_compared;
      if (conv.size() != kPerFrame) {
        ++incomplete_;
        r_.records.push_back(rec);
        ++r_.frames_mismatched;
        add_divergences(r_, {Divergence{rec.frame_index, "traced_conversions", kPerFrame,
                                        static_cast<int64_t>(conv.size())}});
        continue;
      }
      bool locked[fw::kCarriers];
      for (int k = 0; k < fw::kCarriers; ++k) locked[k] = (sched_.lock_bits[n] >> k) & 1u;
      // The heading the board used (FRAME.heading_turns): with HEADING messages a late one is a
      // host timing matter, counted apart (heading_as_set), not a wrong bit of the live path.
      const std::vector<int64_t> row =
          sim::frame_row(st_.setup.config, rec.frame_index, conv, locked, bf.heading_turns);
      const std::vector<Divergence> d = compare_frame(rec.frame_index, row, bf);
      rec.exact = d.empty();
      add_divergences(r_, d);
      if (rec.exact)
        ++r_.frames_exact;
      else
        ++r_.frames_mismatched;
      if (compare_frame(rec.frame_index, st_.golden, rec.frame_index, bf).empty())
        ++equal_golden_frames_;
      r_.records.push_back(rec);
    }
    r_.analog.frames_compared = r_.frames_compared;
    r_.analog.frames_exact_vs_traced_codes = r_.frames_exact;
    // No SAMPLES in analog mode: the frames expected stand for the blocks sent.
    r_.link.blocks_sent = n_frames_;
    const uint32_t received = static_cast<uint32_t>(got_.size());
    if (received < n_frames_ && r_.link.failure.empty())
      r_.link.failure = std::to_string(n_frames_ - received) + " of " + std::to_string(n_frames_) +
                        " live frames did not arrive";
    if (!trigger_ && r_.link.failure.empty())
      r_.link.failure = "the Timer1 start never came (SET_MODE live not executed?)";
    notes();
    r_.complete = true;
  }

 private:
  // Heading deadline of live frame n: its close (the slot-0 compare after it) minus 3 ms.
  uint64_t heading_deadline(uint32_t n) const {
    return sched_.lead_cycles + static_cast<uint64_t>(n + 1) * sched_.frame_cycles -
           sched_.frame_cycles * 3u / 10u;
  }
  // The hold sits at the deadline of frame hold_frame_, whose heading is not sent yet (heading
  // 0 goes before SET_MODE). advance(k): send the headings up to frame k, move the hold on.
  void advance(uint32_t up_to) {
    while (hold_frame_ <= up_to && hold_frame_ < n_frames_)
      session_.send_heading(sched_.heading_turns[hold_frame_++]);
    if (hold_frame_ < n_frames_)
      board_.hold_after_trigger(heading_deadline(hold_frame_));
    else
      board_.release_hold();
  }

  void notes() {
    const AnalogResult& a = r_.analog;
    const size_t n_conv = static_cast<size_t>(n_frames_) * kPerFrame;
    std::ostringstream note;
    note << "analog: set frames " << sched_.first_frame << ".."
         << sched_.first_frame + n_frames_ - 1 << " injected as "
         << (options_.source == AnalogSource::GoldenCode ? "simavr_mv_for_code(adc.csv code)"
                                                         : "lockin.csv v_q27 rounded to whole mV")
         << " on the Timer1 start; " << a.conversions << " of " << n_conv << " conversions traced, "
         << a.codes_equal_simavr_model << " equal simavr's transfer floor(mV*1023/Vref), "
         << a.codes_equal_device_model << " the device's floor(mV*1024/Vref) (max "
         << a.max_abs_diff_device_lsb << " LSB off), " << equal_golden_
         << " the set's adc.csv (max " << max_golden_diff_ << " LSB off); " << r_.frames_exact
         << " of " << r_.frames_compared << " board frames bit-exact against the host core on the "
         << "traced codes, " << equal_golden_frames_ << " equal to the golden frame";
    if (a.conversions)
      note << "; reads " << read_lat_min_ << ".." << read_lat_max_
           << " cycles after their slot's start (trigger + " << sched_.lead_cycles << " + 2000 k), "
           << lead_min_ << ".." << lead_max_ << " cycles after the injection";
    r_.analog.note = note.str();
    r_.notes.push_back(r_.analog.note);
    if (!trigger_)
      r_.notes.push_back("analog: the Timer1 start never came (SET_MODE live not executed?)");
    if (misaligned_)
      r_.notes.push_back("analog: " + std::to_string(misaligned_) +
                         " conversions read another millivolt level than the one injected for "
                         "them (injection not aligned with the slot grid)");
    if (wrong_input_)
      r_.notes.push_back("analog: " + std::to_string(wrong_input_) +
                         " conversions were read from another ADC input than the channel map's");
    if (unassigned_ || duplicates_)
      r_.notes.push_back("analog: " + std::to_string(unassigned_) +
                         " ADC reads off the slot grid, " + std::to_string(duplicates_) +
                         " conversions read twice");
    if (incomplete_)
      r_.notes.push_back("analog: " + std::to_string(incomplete_) +
                         " frames lack traced conversions");
    if (trace_dropped_)
      r_.notes.push_back("analog: the ADC trace dropped " + std::to_string(trace_dropped_) +
                         " reads");
    if (sched_.clamped_negative)
      r_.notes.push_back("analog: " + std::to_string(sched_.clamped_negative) +
                         " negative lock-in voltages injected as 0 mV");
    r_.notes.push_back(
        sched_.heading_fixed
            ? "analog: heading fixed at " + std::to_string(sched_.heading_turns[0]) +
                  " turns/2^32 (constant over the frames)"
            : "analog: heading from HEADING messages (frame n+1's sent when FRAME n "
              "arrived" +
                  std::string(hold_ ? "; the emulation waited for the host in " +
                                          std::to_string(holds_) + " chunks" +
                                          (holds_forced_ ? ", " + std::to_string(holds_forced_) +
                                                               " holds released without their FRAME"
                                                         : "")
                                    : ", no hold") +
                  "); " + std::to_string(heading_as_set_) + " of " + std::to_string(got_.size()) +
                  " frames used the set's heading");
    if (frames_other_)
      r_.notes.push_back("analog: " + std::to_string(frames_other_) +
                         " frames past the injected part (or repeated) ignored");
  }

  VBoard& board_;
  Session& session_;
  const Stimulus& st_;
  SetResult& r_;
  const AnalogProgress& progress_;
  const AnalogOptions& options_;
  AnalogSchedule sched_;
  uint32_t n_frames_ = 0;
  clock::time_point wall0_;
  // arm(), collect()
  bool hold_ = false;
  uint32_t hold_frame_ = 1;
  uint64_t dropped0_ = 0, holds0_ = 0, holds_ = 0, cycle_at_start_ = 0, trace_dropped_ = 0;
  uint32_t frames_other_ = 0, holds_forced_ = 0;
  std::map<uint32_t, std::pair<p::FrameMsg, double>> got_;
  std::vector<AdcRead> trace_;
  std::optional<uint64_t> trigger_;
  // assign_trace()
  std::vector<int> traced_;  // per conversion: its read's index in trace_, or -1
  uint64_t unassigned_ = 0, duplicates_ = 0, wrong_input_ = 0, misaligned_ = 0, equal_golden_ = 0;
  int max_golden_diff_ = 0;
  uint64_t read_lat_min_ = UINT64_MAX, read_lat_max_ = 0, lead_min_ = UINT64_MAX, lead_max_ = 0;
  // compare()
  uint32_t heading_as_set_ = 0, equal_golden_frames_ = 0, incomplete_ = 0;
};

// The harness's evaluate() on an analog run: timing, accuracy and the link from the records,
// with this mode's bit-exact check (frames against the host core on the traced codes, the codes
// against simavr's transfer) kept. The board's STATUS is kept for the report, but its block
// counters do not apply (no SAMPLES in analog mode), so the link check goes without it.
void analog_evaluate(SetResult& r, const Stimulus& st, HarnessOptions o) {
  o.mode = HilMode::Analog;
  const auto status = r.link.board_status;
  r.link.board_status.reset();
  evaluate(r, st, o);
  r.link.board_status = status;
}

}  // namespace

void run_analog(VBoard& board, Session& session, const Stimulus& st, SetResult& r,
                const AnalogProgress& progress, const AnalogOptions& options,
                const HarnessOptions& evaluation) {
  struct BoardGuard {  // also when a SessionError ends the run: no hold left, trace off
    VBoard& b;
    ~BoardGuard() {
      b.release_hold();
      b.set_adc_trace(false);
    }
  } board_guard{board};
  AnalogRun run(board, session, st, r, progress, options);
  run.configure();
  run.arm();
  run.collect();
  run.assign_trace();
  run.compare();
  analog_evaluate(r, st, evaluation);
}

SetResult run_analog(VBoard& board, Session& session, const Stimulus& st, const HarnessOptions& o,
                     AnalogOptions ao) {
  SetResult r;
  ao.frames = static_cast<uint32_t>(std::min<size_t>(o.max_frames, UINT32_MAX));
  ao.should_stop = o.should_stop;
  run_analog(
      board, session, st, r,
      [&](uint32_t done, uint32_t total) {
        if (o.progress && (done % 10 == 0 || done == total)) o.progress(done, total);
      },
      ao, o);
  if (o.on_record)
    for (const FrameRecord& rec : r.records) o.on_record(rec);
  return r;
}

}  // namespace hc::hil
