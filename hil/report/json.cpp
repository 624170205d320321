#include "hil/report/json.hpp"

#include <filesystem>
#include <optional>
#include <stdexcept>

#include "hil/report/text.hpp"
#include "plot/plot.hpp"

namespace fs = std::filesystem;

namespace hc::hil::report {

namespace {

nlohmann::json rx_json(const proto::RxCounters& c) {
  return {{"ok", c.ok},
          {"crc", c.crc},
          {"truncated", c.truncated},
          {"malformed", c.malformed},
          {"oversized", c.oversized},
          {"unknown_type", c.unknown_type},
          {"bad_length", c.bad_length}};
}

nlohmann::json status_json(const proto::StatusMsg& s) {
  return {{"uptime_ms", s.uptime_ms},
          {"mode", s.mode},
          {"eeprom_status", s.eeprom_status},
          {"fifo_level", s.fifo_level},
          {"frames_sent", s.frames_sent},
          {"blocks_received", s.blocks_received},
          {"max_cycles", s.max_cycles},
          {"rx",
           {{"ok", s.rx_ok},
            {"crc", s.rx_crc},
            {"truncated", s.rx_truncated},
            {"malformed", s.rx_malformed},
            {"oversized", s.rx_oversized},
            {"unknown_type", s.rx_unknown_type},
            {"bad_length", s.rx_bad_length}}},
          {"block_gaps", s.block_gaps},
          {"fifo_underruns", s.fifo_underruns},
          {"fifo_overflows", s.fifo_overflows},
          {"tx_drops", s.tx_drops}};
}

nlohmann::json divergence_json(const Divergence& d) {
  return {{"frame", d.frame}, {"field", d.field}, {"expected", d.expected}, {"got", d.got}};
}

template <typename T>
nlohmann::json opt_json(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

// How the frames that differed from their golden frame came out of the re-run of their blocks.
nlohmann::json recheck_json(const SetResult& r) {
  size_t n[4] = {0, 0, 0, 0};
  for (const auto& rec : r.records) ++n[static_cast<size_t>(rec.recheck)];
  return {{"reproduced", n[static_cast<size_t>(FrameRecord::Recheck::Reproduced)]},
          {"not_reproduced", n[static_cast<size_t>(FrameRecord::Recheck::NotReproduced)]},
          {"no_answer", n[static_cast<size_t>(FrameRecord::Recheck::NoAnswer)]}};
}

}  // namespace

nlohmann::json set_result_json(const SetResult& r) {
  const auto& t = r.timing;
  const auto& a = r.accuracy;
  const auto& l = r.link;
  const auto& an = r.analog;
  const auto& b = r.board;

  nlohmann::json divs = nlohmann::json::array();
  for (const auto& d : r.divergences) divs.push_back(divergence_json(d));
  nlohmann::json lost = nlohmann::json::object();
  for (const auto& [reason, n] : lost_by_reason(r)) lost[reason] = n;
  nlohmann::json cs = nlohmann::json::object();
  for (const auto& c : checks(r))
    cs[c.name] = {{"status", status_str(c.status)}, {"message", c.message}};

  std::string build_id = b.build_id;
  return {
      {"name", r.name},
      {"dir", r.dir},
      {"mode", hil_mode_name(r.mode)},
      {"port", r.port},
      {"verdict", set_verdict_str(r)},
      {"verdict_code", !r.complete && r.verdict == Verdict::Pass
                           ? nlohmann::json(nullptr)
                           : nlohmann::json(static_cast<int>(r.verdict))},
      {"complete", r.complete},
      {"blocks_recorded", r.records.size()},
      {"board",
       {{"firmware_version", b.firmware_version},
        {"build_id", build_id},
        {"protocol_version", b.hello.protocol_version},
        {"eeprom_status", b.eeprom_status},
        {"eeprom_status_code", b.hello.eeprom_status},
        {"mode_at_handshake", b.hello.mode},
        {"reset_flags", b.hello.reset_flags},
        {"max_block_codes", b.hello.max_block_codes},
        {"fifo_capacity", b.hello.fifo_capacity},
        {"handshake_s", b.handshake_s},
        {"hellos_sent", b.hellos_sent}}},
      {"bit_exact",
       {{"frames_compared", r.frames_compared},
        {"frames_exact", r.frames_exact},
        {"frames_mismatched", r.frames_mismatched},
        {"ok", r.frames_mismatched == 0 && r.divergences.empty()},
        {"first_divergence",
         r.divergences.empty() ? nlohmann::json(nullptr) : divergence_json(r.divergences.front())},
        {"divergences", divs},
        {"recheck", recheck_json(r)}}},
      {"timing",
       {{"period_checked", t.period_checked},
        {"periods", t.periods},
        {"period_mean_us", t.period_mean_us},
        {"period_std_us", t.period_std_us},
        {"period_min_us", t.period_min_us},
        {"period_max_us", t.period_max_us},
        {"period_error_pct", t.period_error_pct},
        {"period_tolerance_pct", t.period_tolerance_pct},
        {"host_jitter_std_us", t.host_jitter_std_us},
        {"host_jitter_max_us", t.host_jitter_max_us},
        {"cycles_max", t.cycles_max},
        {"cycles_mean", t.cycles_mean},
        {"cycles_budget", t.cycles_budget},
        {"periods_excluded", t.periods_excluded},
        {"failed", timing_failures(t)},
        {"underruns", t.underruns},
        {"underrun_counter", t.underrun_counter},
        {"wall_s", t.wall_s},
        {"frames_per_wall_s", t.frames_per_wall_s},
        {"period_ok", t.period_ok},
        {"cycles_ok", t.cycles_ok},
        {"cycles_judged", t.cycles_judged},
        {"underrun_ok", t.underrun_ok}}},
      {"accuracy",
       {{"available", a.available},
        {"carrier", a.carrier},
        {"frames_used", a.frames_used},
        {"frames_excluded", a.frames_excluded},
        {"bias_x_mm", a.bias_x_mm},
        {"bias_y_mm", a.bias_y_mm},
        {"sigma_x_mm", a.sigma_x_mm},
        {"sigma_y_mm", a.sigma_y_mm},
        {"mean_mm", a.mean_mm},
        {"p95_mm", a.p95_mm},
        {"max_mm", a.max_mm},
        {"budget_mm", opt_json(a.budget_mm)},
        {"paper_sigma_x_mm", opt_json(a.paper_sigma_x_mm)},
        {"paper_sigma_y_mm", opt_json(a.paper_sigma_y_mm)},
        {"ok", a.ok}}},
      {"link",
       {{"blocks_sent", l.blocks_sent},
        {"frames_received", l.frames_received},
        {"frames_lost", l.frames_lost},
        {"frames_lost_accounted", l.frames_lost_accounted},
        {"frames_lost_unaccounted",
         l.frames_lost > l.frames_lost_accounted ? l.frames_lost - l.frames_lost_accounted : 0u},
        {"lost_by_reason", lost},
        {"host",
         {{"rx", rx_json(l.host.rx)},
          {"rx_dropped", l.host.rx_dropped()},
          {"board_seq_missing", l.host.board_seq_missing},
          {"board_seq_gaps", l.host.board_seq_gaps},
          {"board_seq_repeats", l.host.board_seq_repeats},
          {"retries", l.host.retries},
          {"naks", l.host.naks},
          {"bytes_sent", l.host.bytes_sent},
          {"bytes_received", l.host.bytes_received}}},
        {"board_status", l.board_status ? status_json(*l.board_status) : nlohmann::json(nullptr)},
        {"frames_damaged_past_crc", l.frames_damaged_past_crc},
        {"nak_fifo_full", l.nak_fifo_full},
        {"naks_other", l.naks_other},
        {"timeouts", l.timeouts},
        {"disconnected", l.disconnected},
        {"fault_injection", l.fault_injection},
        {"faults_injected", l.faults_injected},
        {"failure", l.failure},
        {"ok", l.ok}}},
      {"analog",
       {{"ran", an.ran},
        {"conversions", an.conversions},
        {"codes_equal_simavr_model", an.codes_equal_simavr_model},
        {"codes_equal_device_model", an.codes_equal_device_model},
        {"max_abs_diff_device_lsb", an.max_abs_diff_device_lsb},
        {"frames_exact_vs_traced_codes", an.frames_exact_vs_traced_codes},
        {"frames_compared", an.frames_compared},
        {"note", an.note}}},
      {"checks", cs},
      {"notes", r.notes},
  };
}

nlohmann::json run_summary_json(const std::vector<SetResult>& sets,
                                const nlohmann::json& run_info) {
  nlohmann::json a = nlohmann::json::array();
  nlohmann::json counts = nlohmann::json::object();
  bool sets_complete = true;
  std::vector<SetResult> done;  // the sets that finished, for the verdict so far
  for (const auto& s : sets) {
    a.push_back(set_result_json(s));
    const std::string v = set_verdict_str(s);
    counts[v] = counts.value(v, 0) + 1;
    sets_complete = sets_complete && s.complete;
    if (s.complete) done.push_back(s);
  }
  // Final only once the run says it finished; until then (a summary rewritten mid-run, or left
  // behind by a killed process) there is no verdict and no exit code, only the verdict so far.
  const bool finished = run_info.is_object() && run_info.contains("finished");
  const bool interrupted = run_info.is_object() && run_info.value("interrupted", false);
  const size_t planned =
      run_info.is_object() && run_info.contains("sets") && run_info["sets"].is_array()
          ? run_info["sets"].size()
          : sets.size();
  const bool complete = finished && !interrupted && sets_complete && sets.size() >= planned;
  Verdict w = worst_verdict(sets);
  // A run that ended without every set finished (interrupted, handshake failed, link died) is
  // a link failure, as `hypercube hil`'s exit code says.
  if (finished && !complete) w = Verdict::Link;
  nlohmann::json j = {
      {"format", "hypercube-hil-summary"},
      {"version", 1},
      {"written_at", utc_now()},
      {"run", run_info},
      {"complete", complete},
      {"finished", finished},
      {"verdict", finished ? verdict_name(w) : "incomplete"},
      {"exit_code", finished ? nlohmann::json(static_cast<int>(w)) : nlohmann::json(nullptr)},
      {"verdicts", counts},
      {"sets", a}};
  if (!finished) j["verdict_so_far"] = verdict_name(worst_verdict(done));
  return j;
}

void write_summary(const std::string& out_dir, const std::vector<SetResult>& sets,
                   const nlohmann::json& run_info) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error("cannot create the folder " + out_dir + ": " + ec.message());
  plot::write_file_atomic((fs::path(out_dir) / "summary.json").string(),
                          run_summary_json(sets, run_info).dump(2) + "\n");
}

}  // namespace hc::hil::report
