#include "hil/analog.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <sstream>

#include "firmware/core/schedule.hpp"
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

void add_divergence(SetResult& r, uint32_t frame, const std::string& field, int64_t expected,
                    int64_t got) {
  if (r.divergences.size() < 20) r.divergences.push_back(Divergence{frame, field, expected, got});
}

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

void run_analog(VBoard& board, Session& session, const Stimulus& st, SetResult& r,
                const AnalogProgress& progress, const AnalogOptions& options) {
  using clock = std::chrono::steady_clock;
  r.name = st.name;
  r.dir = st.dir;
  r.mode = HilMode::Analog;
  r.port = session.port();
  r.complete = false;
  const auto wall0 = clock::now();

  AnalogSchedule sched;
  {
    vec::Table lockin, adc, pll;
    nlohmann::json manifest;
    try {
      const vec::VectorSet set(st.dir);
      lockin = set.load("lockin");
      adc = set.load("adc");
      pll = set.load("pll");
      manifest = set.manifest();
    } catch (const vec::VectorSetError& e) {
      throw AnalogError(st.dir +
                        ": analog mode needs lockin.csv, adc.csv and pll.csv: " + e.what());
    }
    sched = analog_schedule(st.dir, st.config, st.setup, lockin, adc, pll, st.golden, manifest,
                            options, board.config().avcc_mv);
  }
  const uint32_t n_frames = sched.frames;

  // 1. Configure: the set's calibration and map, the heading fixed or from HEADING messages.
  p::DeviceConfig cfg = st.config;
  cfg.heading_source = sched.heading_fixed ? p::kHeadingFixed : p::kHeadingFromHost;
  cfg.heading_fixed_turns = sched.heading_fixed ? sched.heading_turns[0] : 0;
  cfg.boot_mode = p::kModeIdle;
  session.set_mode(p::kModeIdle, false);
  session.set_config(cfg);

  // 2. Arm the injection on the Timer1 start, trace on, live.
  board.set_adc_trace(false);
  (void)board.drain_adc_trace();
  const uint64_t dropped0 = board.adc_trace_dropped();
  board.schedule_at_trigger(kTimer1StartTrigger, sched.adc, sched.pins);
  if (!sched.heading_fixed) session.send_heading(sched.heading_turns[0]);
  board.set_adc_trace(true);
  // Heading deadline of live frame n: its close (the slot-0 compare after it) minus 3 ms.
  const bool hold = !sched.heading_fixed && options.hold_for_heading;
  auto heading_deadline = [&](uint32_t n) {
    return sched.lead_cycles + static_cast<uint64_t>(n + 1) * sched.frame_cycles -
           sched.frame_cycles * 3u / 10u;
  };
  struct BoardGuard {  // also when a SessionError ends the run: no hold left, trace off
    VBoard& b;
    ~BoardGuard() {
      b.release_hold();
      b.set_adc_trace(false);
    }
  } board_guard{board};
  const uint64_t holds0 = board.hold_count();
  // The hold sits at the deadline of frame hold_frame, whose heading is not sent yet (heading
  // 0 goes before SET_MODE). advance(k): send the headings up to frame k, move the hold on.
  uint32_t hold_frame = 1;
  auto advance = [&](uint32_t up_to) {
    while (hold_frame <= up_to && hold_frame < n_frames)
      session.send_heading(sched.heading_turns[hold_frame++]);
    if (hold_frame < n_frames)
      board.hold_after_trigger(heading_deadline(hold_frame));
    else
      board.release_hold();
  };
  if (hold) board.hold_after_trigger(heading_deadline(1));
  const uint64_t cycle_at_start = board.cycles();
  session.set_mode(p::kModeLive, true);

  // 3. Collect frames 0..n_frames-1 (HEADING of frame n+1 as soon as frame n is in).
  std::map<uint32_t, std::pair<p::FrameMsg, double>> got;
  const double emulated_s =
      static_cast<double>(n_frames) * sched.frame_cycles / board.frequency_hz();
  const auto timeout = std::chrono::milliseconds(
      options.timeout_ms ? options.timeout_ms : static_cast<uint32_t>(30000 + 2000 * emulated_s));
  const auto deadline = clock::now() + timeout;
  uint32_t frames_other = 0, holds_forced = 0;
  while (got.size() < n_frames && clock::now() < deadline &&
         !(options.should_stop && options.should_stop())) {
    auto m = session.receive(std::chrono::milliseconds(200));
    if (!m) {
      if (!board.running()) break;
      // Held with no FRAME coming: the one that would move the hold on was lost. Send the
      // next heading anyway (counted), so the run goes on.
      if (hold && board.held()) {
        ++holds_forced;
        advance(hold_frame);
      }
      continue;
    }
    if (m->type != p::msg::kFrame) continue;
    p::FrameMsg f{};
    if (!p::parse_frame(m->payload.data(), static_cast<uint16_t>(m->payload.size()), &f)) continue;
    if (f.frame_index >= n_frames || got.count(f.frame_index)) {
      ++frames_other;
      continue;
    }
    got[f.frame_index] = {f, m->host_time_s};
    if (options.on_frame) options.on_frame(f, m->host_time_s);
    if (hold)
      advance(f.frame_index + 1);
    else if (!sched.heading_fixed && f.frame_index + 1 < n_frames)
      session.send_heading(sched.heading_turns[f.frame_index + 1]);
    if (progress) progress(static_cast<uint32_t>(got.size()), n_frames);
  }
  board.release_hold();  // before SET_MODE idle: a held board could not answer it
  session.set_mode(p::kModeIdle, false);
  const uint64_t holds = board.hold_count() - holds0;
  board.set_adc_trace(false);
  const std::vector<AdcRead> trace = board.drain_adc_trace();
  const uint64_t trace_dropped = board.adc_trace_dropped() - dropped0;
  try {
    r.link.board_status = session.get_status();
  } catch (const SessionError&) {
    // The status is informative; a link failure here is reported by the counters.
  }
  const auto trig = board.trigger_cycle();

  // 4. The trace: each read to its conversion (by the slot interrupt that read it).
  AnalogResult& a = r.analog;
  a = AnalogResult{};
  a.ran = true;
  const size_t n_conv = static_cast<size_t>(n_frames) * kPerFrame;
  std::vector<int> traced(n_conv, -1);  // index into trace
  uint64_t unassigned = 0, duplicates = 0, wrong_input = 0, misaligned = 0, equal_golden = 0;
  int max_golden_diff = 0;
  if (trig && *trig >= cycle_at_start) {
    const Slotting sl{*trig, sched.lead_cycles, fw::kSlotCycles};
    for (size_t t = 0; t < trace.size(); ++t) {
      uint32_t frame = 0;
      uint8_t index = 0;
      if (trace[t].cycle < *trig || !sl.conversion_of(trace[t].cycle, &frame, &index)) {
        ++unassigned;
        continue;
      }
      if (frame >= n_frames) continue;  // after the set's part: the board ran on until idle
      const size_t c = static_cast<size_t>(frame) * kPerFrame + index;
      if (traced[c] >= 0) {
        ++duplicates;
        continue;
      }
      traced[c] = static_cast<int>(t);
    }
  }
  // Where the reads fell: cycles after the compare match of the slot that read them, and how
  // long after its injection each conversion was read.
  uint64_t read_lat_min = UINT64_MAX, read_lat_max = 0, lead_min = UINT64_MAX, lead_max = 0;
  for (size_t c = 0; c < n_conv; ++c) {
    if (traced[c] < 0) continue;
    const AnalogConversion& sc = sched.conversions[c];
    const AdcRead& rd = trace[static_cast<size_t>(traced[c])];
    ++a.conversions;
    const uint64_t rel = rd.cycle - *trig;
    const uint64_t slot_start =
        sched.lead_cycles +
        (rel + fw::kSlotCycles / 2 - sched.lead_cycles) / fw::kSlotCycles * fw::kSlotCycles;
    read_lat_min = std::min(read_lat_min, rel - slot_start);
    read_lat_max = std::max(read_lat_max, rel - slot_start);
    if (rel >= sc.cycle) {
      lead_min = std::min(lead_min, rel - sc.cycle);
      lead_max = std::max(lead_max, rel - sc.cycle);
    }
    if (rd.input != sc.input) ++wrong_input;
    if (rd.millivolts != sc.mv) ++misaligned;
    if (rd.code == simavr_adc_code(sc.mv, sched.vref_mv)) ++a.codes_equal_simavr_model;
    const uint16_t dev = device_adc_code(sc.mv, sched.vref_mv);
    if (rd.code == dev) ++a.codes_equal_device_model;
    a.max_abs_diff_device_lsb =
        std::max(a.max_abs_diff_device_lsb, std::abs(int{rd.code} - int{dev}));
    if (rd.code == sc.golden) ++equal_golden;
    max_golden_diff = std::max(max_golden_diff, std::abs(int{rd.code} - int{sc.golden}));
  }

  // 5. Frames: the board's against the host core on the traced codes (bit-exact), and against
  // the golden frame (the set's ADC model: exact only with source GoldenCode).
  r.records.clear();
  r.divergences.clear();
  r.frames_compared = r.frames_exact = r.frames_mismatched = 0;
  uint32_t heading_as_set = 0, equal_golden_frames = 0, incomplete = 0;
  uint64_t cyc_sum = 0;
  uint32_t cyc_max = 0;
  std::vector<double> periods;
  bool have_ts = false;
  uint32_t last_ts = 0;
  static const char* kFields[] = {"flags", "s_phi_q29", "s_psi_q29", "x_um", "y_um"};
  for (uint32_t n = 0; n < n_frames; ++n) {
    FrameRecord rec;
    rec.frame_index = sched.first_frame + n;
    const auto it = got.find(n);
    if (it == got.end()) {
      rec.lost_reason = board.running() ? "timeout" : "board stopped";
      r.records.push_back(rec);
      have_ts = false;
      continue;
    }
    rec.received = true;
    rec.board = it->second.first;
    rec.host_arrival_s = it->second.second;
    const p::FrameMsg& bf = rec.board;
    cyc_sum += bf.cycles;
    cyc_max = std::max(cyc_max, bf.cycles);
    if (have_ts)
      periods.push_back(static_cast<double>(static_cast<uint32_t>(bf.timestamp_us - last_ts)));
    have_ts = true;
    last_ts = bf.timestamp_us;
    if (bf.heading_turns == sched.heading_turns[n]) ++heading_as_set;
    std::vector<ChainConversion> conv;
    conv.reserve(kPerFrame);
    for (uint32_t i = 0; i < kPerFrame; ++i) {
      const size_t c = static_cast<size_t>(n) * kPerFrame + i;
      if (traced[c] < 0) break;
      const AnalogConversion& sc = sched.conversions[c];
      conv.push_back(ChainConversion{sc.sample, sc.channel,
                                     trace[static_cast<size_t>(traced[c])].code, sc.v_q27});
    }
    if (conv.size() != kPerFrame) {
      ++incomplete;
      rec.lost_reason = "";
      r.records.push_back(rec);
      ++r.frames_compared;
      ++r.frames_mismatched;
      add_divergence(r, rec.frame_index, "traced_conversions", kPerFrame,
                     static_cast<int64_t>(conv.size()));
      continue;
    }
    bool locked[fw::kCarriers];
    for (int k = 0; k < fw::kCarriers; ++k) locked[k] = (sched.lock_bits[n] >> k) & 1u;
    // The heading the board used (FRAME.heading_turns): with HEADING messages a late one is a
    // host timing matter, counted apart (heading_as_set), not a wrong bit of the live path.
    const std::vector<int64_t> row =
        sim::frame_row(st.setup.config, rec.frame_index, conv, locked, bf.heading_turns);
    bool exact = true, golden_exact = true;
    for (int k = 0; k < fw::kCarriers; ++k) {
      const p::CarrierResult& b = bf.carrier[k];
      const int64_t got_v[] = {b.flags, b.s_phi_q29, b.s_psi_q29, b.x_um, b.y_um};
      const p::CarrierResult g = golden_carrier(st, rec.frame_index, k);
      const int64_t gold_v[] = {g.flags, g.s_phi_q29, g.s_psi_q29, g.x_um, g.y_um};
      for (int fi = 0; fi < 5; ++fi) {
        const int64_t want = row[sim::frames_col(k, kFields[fi])];
        if (got_v[fi] != want) {
          if (exact || r.divergences.size() < 20)
            add_divergence(r, rec.frame_index, "c" + std::to_string(k) + "_" + kFields[fi], want,
                           got_v[fi]);
          exact = false;
        }
        if (got_v[fi] != gold_v[fi]) golden_exact = false;
      }
    }
    rec.exact = exact;
    ++r.frames_compared;
    if (exact)
      ++r.frames_exact;
    else
      ++r.frames_mismatched;
    if (golden_exact) ++equal_golden_frames;
    r.records.push_back(rec);
  }
  a.frames_compared = r.frames_compared;
  a.frames_exact_vs_traced_codes = r.frames_exact;

  // 6. Timing (the board's own clock: emulated, so the period is exact unless a slot was lost)
  // and the link.
  TimingResult& tm = r.timing;
  tm.wall_s = std::chrono::duration<double>(clock::now() - wall0).count();
  tm.frames_per_wall_s = tm.wall_s > 0 ? static_cast<double>(got.size()) / tm.wall_s : 0;
  tm.cycles_max = cyc_max;
  tm.cycles_mean = got.empty() ? 0 : static_cast<double>(cyc_sum) / static_cast<double>(got.size());
  tm.cycles_ok = cyc_max <= tm.cycles_budget;
  tm.periods = periods.size();
  if (!periods.empty()) {
    double sum = 0, sq = 0;
    tm.period_min_us = *std::min_element(periods.begin(), periods.end());
    tm.period_max_us = *std::max_element(periods.begin(), periods.end());
    for (double v : periods) sum += v;
    tm.period_mean_us = sum / static_cast<double>(periods.size());
    for (double v : periods) sq += (v - tm.period_mean_us) * (v - tm.period_mean_us);
    tm.period_std_us = std::sqrt(sq / static_cast<double>(periods.size()));
    tm.period_error_pct = (tm.period_mean_us - st.frame_period_us) / st.frame_period_us * 100.0;
    tm.period_checked = true;
    tm.period_ok = std::abs(tm.period_error_pct) <= tm.period_tolerance_pct;
  }
  LinkResult& lk = r.link;
  lk.host = session.counters();
  lk.frames_received = static_cast<uint32_t>(got.size());
  lk.frames_lost = n_frames - lk.frames_received;
  lk.ok = lk.frames_lost == 0;
  if (!lk.ok && lk.failure.empty())
    lk.failure = std::to_string(lk.frames_lost) + " of " + std::to_string(n_frames) +
                 " live frames did not arrive";

  // 7. Verdict and notes.
  const bool codes_ok = a.conversions == n_conv && a.codes_equal_simavr_model == a.conversions &&
                        misaligned == 0 && wrong_input == 0 && duplicates == 0;
  if (!lk.ok || !trig)
    r.verdict = Verdict::Link;
  else if (r.frames_mismatched > 0 || !codes_ok)
    r.verdict = Verdict::Mismatch;
  else if (!tm.cycles_ok || !tm.period_ok)
    r.verdict = Verdict::Timing;
  else
    r.verdict = Verdict::Pass;

  std::ostringstream note;
  note << "analog: set frames " << sched.first_frame << ".." << sched.first_frame + n_frames - 1
       << " injected as "
       << (options.source == AnalogSource::GoldenCode ? "simavr_mv_for_code(adc.csv code)"
                                                      : "lockin.csv v_q27 rounded to whole mV")
       << " on the Timer1 start; " << a.conversions << " of " << n_conv << " conversions traced, "
       << a.codes_equal_simavr_model << " equal simavr's transfer floor(mV*1023/Vref), "
       << a.codes_equal_device_model << " the device's floor(mV*1024/Vref) (max "
       << a.max_abs_diff_device_lsb << " LSB off), " << equal_golden << " the set's adc.csv (max "
       << max_golden_diff << " LSB off); " << r.frames_exact << " of " << r.frames_compared
       << " board frames bit-exact against the host core on the "
       << "traced codes, " << equal_golden_frames << " equal to the golden frame";
  if (a.conversions)
    note << "; reads " << read_lat_min << ".." << read_lat_max
         << " cycles after their slot's start (trigger + " << sched.lead_cycles << " + 2000 k), "
         << lead_min << ".." << lead_max << " cycles after the injection";
  a.note = note.str();
  r.notes.push_back(a.note);
  if (!trig) r.notes.push_back("analog: the Timer1 start never came (SET_MODE live not executed?)");
  if (misaligned)
    r.notes.push_back("analog: " + std::to_string(misaligned) +
                      " conversions read another millivolt level than the one injected for them "
                      "(injection not aligned with the slot grid)");
  if (wrong_input)
    r.notes.push_back("analog: " + std::to_string(wrong_input) +
                      " conversions were read from another ADC input than the channel map's");
  if (unassigned || duplicates)
    r.notes.push_back("analog: " + std::to_string(unassigned) + " ADC reads off the slot grid, " +
                      std::to_string(duplicates) + " conversions read twice");
  if (incomplete)
    r.notes.push_back("analog: " + std::to_string(incomplete) + " frames lack traced conversions");
  if (trace_dropped)
    r.notes.push_back("analog: the ADC trace dropped " + std::to_string(trace_dropped) + " reads");
  if (sched.clamped_negative)
    r.notes.push_back("analog: " + std::to_string(sched.clamped_negative) +
                      " negative lock-in voltages injected as 0 mV");
  r.notes.push_back(
      sched.heading_fixed
          ? "analog: heading fixed at " + std::to_string(sched.heading_turns[0]) +
                " turns/2^32 (constant over the frames)"
          : "analog: heading from HEADING messages (frame n+1's sent when FRAME n "
            "arrived" +
                std::string(hold ? "; the emulation waited for the host in " +
                                       std::to_string(holds) + " chunks" +
                                       (holds_forced ? ", " + std::to_string(holds_forced) +
                                                           " holds released without their FRAME"
                                                     : "")
                                 : ", no hold") +
                "); " + std::to_string(heading_as_set) + " of " + std::to_string(got.size()) +
                " frames used the set's heading");
  if (frames_other)
    r.notes.push_back("analog: " + std::to_string(frames_other) +
                      " frames past the injected part (or repeated) ignored");
  r.complete = true;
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
      ao);
  // evaluate() recomputes timing, accuracy and the link from the records and keeps this mode's
  // bit-exact counts (frames against the host core on the traced codes); a code mismatch found
  // here is a mismatch too.
  const Verdict inner = r.verdict;
  const auto status = r.link.board_status;
  r.link.blocks_sent = static_cast<uint32_t>(r.records.size());  // frames expected (no blocks)
  r.link.board_status.reset();  // its block counters do not apply: no SAMPLES in analog mode
  evaluate(r, st, o);
  r.link.board_status = status;
  if (r.verdict != Verdict::Link && inner == Verdict::Mismatch) r.verdict = Verdict::Mismatch;
  if (o.on_record)
    for (const FrameRecord& rec : r.records) o.on_record(rec);
  return r;
}

}  // namespace hc::hil
