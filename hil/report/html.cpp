#include "hil/report/html.hpp"

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "hil/report/plots.hpp"
#include "hil/report/text.hpp"
#include "plot/plot.hpp"

namespace fs = std::filesystem;

namespace hc::hil::report {

namespace {

void kv_row(std::ostringstream& o, const std::string& k, const std::string& v) {
  o << "<tr><th>" << h(k) << "</th><td>" << h(v) << "</td></tr>\n";
}

std::string json_text(const nlohmann::json& v) {
  return v.is_string() ? v.get<std::string>() : v.dump();
}

void set_section(std::ostringstream& o, const std::string& out_dir, const SetResult& r,
                 const std::vector<Plot>& plots) {
  const std::string id = set_folder_name(r);
  o << "<section id=\"" << h(id) << "\">\n<h2>" << h(r.name) << " (" << hil_mode_name(r.mode)
    << "): <span class=\"v-" << set_verdict_str(r) << "\">" << set_verdict_str(r) << "</span>"
    << (r.complete ? "" : " <span class=\"warn\">(unfinished)</span>") << "</h2>\n";
  o << "<p>" << h(r.dir) << " on " << h(r.port) << "; firmware " << h(r.board.firmware_version)
    << " build " << h(r.board.build_id) << ", " << h(r.board.eeprom_status) << ".</p>\n";

  // The frame log where frame_log_path() puts it, or beside the report as <set>_<mode>.frames.csv.
  for (const std::string& log :
       {id + "/frames.csv", r.name + "_" + hil_mode_name(r.mode) + ".frames.csv"}) {
    if (!fs::exists(fs::path(out_dir) / log)) continue;
    o << "<p>Every block sent, frame by frame: <a href=\"" << h(log) << "\">" << h(log)
      << "</a>.</p>\n";
    break;
  }
  o << "<table class=\"checks\"><tr><th>check</th><th>result</th><th>figures</th></tr>\n";
  for (const auto& c : checks(r))
    o << "<tr class=\"" << status_str(c.status) << "\"><td>" << h(c.name) << "</td><td>"
      << status_str(c.status) << "</td><td>" << h(c.message) << "</td></tr>\n";
  o << "</table>\n";

  if (!r.divergences.empty()) {
    o << "<h3>First divergences</h3>\n<table><tr><th>frame</th><th>field</th><th>expected</th>"
         "<th>got</th></tr>\n";
    for (const auto& d : r.divergences)
      o << "<tr><td>" << d.frame << "</td><td>" << h(d.field) << "</td><td>" << d.expected
        << "</td><td>" << d.got << "</td></tr>\n";
    o << "</table>\n";
  }

  const auto& l = r.link;
  o << "<h3>Link accounting</h3>\n<table class=\"kv\">\n";
  kv_row(o, "blocks sent / frames received / lost / accounted",
         fmt("%u / %u / %u / %u", l.blocks_sent, l.frames_received, l.frames_lost,
             l.frames_lost_accounted));
  const auto& rx = l.host.rx;
  kv_row(
      o, "host decoder",
      fmt("ok %u, crc %u, truncated %u, malformed %u, oversized %u, unknown type %u, bad "
          "length %u",
          rx.ok, rx.crc, rx.truncated, rx.malformed, rx.oversized, rx.unknown_type, rx.bad_length));
  kv_row(o, "board seq missing / gaps / repeats",
         fmt("%u / %u / %u", l.host.board_seq_missing, l.host.board_seq_gaps,
             l.host.board_seq_repeats));
  kv_row(o, "retries / NAKs (FIFO full, other) / timeouts",
         fmt("%u / %u (%u, %u) / %u", l.host.retries, l.host.naks, l.nak_fifo_full, l.naks_other,
             l.timeouts));
  kv_row(o, "bytes sent / received",
         fmt("%llu / %llu", static_cast<unsigned long long>(l.host.bytes_sent),
             static_cast<unsigned long long>(l.host.bytes_received)));
  if (l.board_status) {
    const auto& s = *l.board_status;
    kv_row(o, "board STATUS",
           fmt("frames sent %u, blocks received %u, max cycles %u, rx ok %u crc %u truncated %u "
               "malformed %u oversized %u unknown %u bad length %u, block gaps %u, FIFO "
               "underruns %u overflows %u, tx drops %u, uptime %u ms",
               s.frames_sent, s.blocks_received, s.max_cycles, s.rx_ok, s.rx_crc, s.rx_truncated,
               s.rx_malformed, s.rx_oversized, s.rx_unknown_type, s.rx_bad_length, s.block_gaps,
               s.fifo_underruns, s.fifo_overflows, s.tx_drops, s.uptime_ms));
  } else {
    kv_row(o, "board STATUS", "not read (the run ended before GET_STATUS)");
  }
  if (l.fault_injection) kv_row(o, "faults injected", std::to_string(l.faults_injected));
  if (l.disconnected) kv_row(o, "disconnected", "yes");
  if (!l.failure.empty()) kv_row(o, "failure", l.failure);
  o << "</table>\n";

  const auto by = lost_by_reason(r);
  if (!by.empty()) {
    o << "<h3>Lost frames by reason</h3>\n<table><tr><th>reason</th><th>frames</th><th>first "
         "frames</th></tr>\n";
    for (const auto& [reason, n] : by) {
      std::string first;
      size_t shown = 0;
      for (const auto& rec : r.records) {
        if (rec.received || (rec.lost_reason.empty() ? "unknown" : rec.lost_reason) != reason)
          continue;
        if (shown++ == 10) {
          first += " ...";
          break;
        }
        first += (first.empty() ? "" : " ") + std::to_string(rec.frame_index);
      }
      o << "<tr><td>" << h(reason) << "</td><td>" << n << "</td><td>" << h(first) << "</td></tr>\n";
    }
    o << "</table>\n";
  } else if (l.fault_injection) {
    o << "<p>Fault injection: no frame lost.</p>\n";
  }

  if (r.analog.ran || r.mode == HilMode::Analog) {
    const auto& an = r.analog;
    o << "<h3>Analog mode</h3>\n<table class=\"kv\">\n";
    kv_row(o, "ADC conversions", std::to_string(an.conversions));
    kv_row(o, "codes = simavr transfer of the injected mV",
           std::to_string(an.codes_equal_simavr_model));
    kv_row(o, "codes = device (dsp/adc) transfer", std::to_string(an.codes_equal_device_model));
    kv_row(o, "max |code - device model| (LSB)", std::to_string(an.max_abs_diff_device_lsb));
    kv_row(o, "frames exact on the traced codes",
           fmt("%llu of %llu", static_cast<unsigned long long>(an.frames_exact_vs_traced_codes),
               static_cast<unsigned long long>(an.frames_compared)));
    if (!an.note.empty()) kv_row(o, "note", an.note);
    o << "</table>\n";
  }

  if (!r.notes.empty()) {
    o << "<h3>Notes</h3>\n<ul>\n";
    for (const auto& n : r.notes) o << "<li>" << h(n) << "</li>\n";
    o << "</ul>\n";
  }

  o << "<h3>Plots</h3>\n<div class=\"plots\">\n";
  for (const auto& p : plots) {
    if (p.missing.empty()) {
      o << "<figure><a href=\"" << h(p.file) << "\"><img src=\"" << h(p.file) << "\" alt=\""
        << h(p.title) << "\"/></a><figcaption>" << h(p.title) << " (<a href=\"" << h(p.file)
        << "\">" << h(p.file) << "</a>)</figcaption></figure>\n";
    } else if (p.no_data) {
      o << "<p class=\"nodata\">" << h(p.title) << ": not drawn, " << h(p.missing) << ".</p>\n";
    } else {
      o << "<p class=\"missing\">Plot missing: " << h(p.title) << " (" << h(p.file)
        << "): " << h(p.missing) << "</p>\n";
    }
  }
  o << "</div>\n</section>\n";
}

const char* kCss = R"(body{font-family:sans-serif;margin:1.5em;color:#222}
table{border-collapse:collapse;margin:0.5em 0}
td,th{border:1px solid #bbb;padding:2px 6px;text-align:left;font-size:90%}
th{background:#eee}
.v-pass{color:#1a7f37}.v-mismatch,.v-timing,.v-accuracy,.v-link{color:#c62828}
tr.fail td{background:#fde0e0}tr.skipped td{color:#777}
.warn,.missing{color:#c62828;font-weight:bold}.nodata{color:#777}
figure{display:inline-block;width:48%;margin:0.5%}figure img{width:100%;border:1px solid #ddd}
)";

}  // namespace

std::string write_html_report(const std::string& out_dir, const std::vector<SetResult>& sets,
                              const nlohmann::json& run_info) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error("cannot create the folder " + out_dir + ": " + ec.message());

  std::vector<std::vector<Plot>> plots;
  std::string problems;
  for (const auto& r : sets) {
    try {
      plots.push_back(draw_set_plots(out_dir, r));
    } catch (const std::exception& e) {
      // The set's folder or a data file could not be written: the report still says so.
      plots.push_back({Plot{"plots", set_folder_name(r) + "/", e.what(), false}});
    }
    for (const auto& p : plots.back())
      if (!p.missing.empty() && !p.no_data)
        problems += (problems.empty() ? "" : "; ") + std::string("plot ") + p.file +
                    " missing: " + p.missing;
  }

  const Verdict w = worst_verdict(sets);
  const bool complete =
      std::all_of(sets.begin(), sets.end(), [](const SetResult& s) { return s.complete; });
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n"
    << "<title>hypercube hil: " << verdict_name(w) << "</title>\n<style>\n"
    << kCss << "</style>\n</head>\n<body>\n<h1>hypercube hil: <span class=\"v-" << verdict_name(w)
    << "\">" << verdict_name(w) << "</span> (exit " << static_cast<int>(w) << ")</h1>\n";
  if (!complete)
    o << "<p class=\"warn\">The run is unfinished (still running or interrupted): sets marked * "
         "did not complete.</p>\n";
  o << "<p>Written " << utc_now() << ".</p>\n<table class=\"kv\">\n";
  if (run_info.is_object())
    for (const auto& [k, v] : run_info.items()) kv_row(o, k, json_text(v));
  o << "</table>\n";

  o << "<h2>Summary</h2>\n<table class=\"summary\"><tr>";
  for (const auto& head : summary_heads()) o << "<th>" << h(head) << "</th>";
  o << "</tr>\n";
  for (const auto& r : sets) {
    const auto c = summary_row(r);
    o << "<tr><td><a href=\"#" << h(set_folder_name(r)) << "\">" << h(c[0]) << "</a></td>";
    for (size_t i = 1; i < c.size(); ++i)
      o << "<td" << (i == 2 ? " class=\"v-" + std::string(set_verdict_str(r)) + "\"" : "") << ">"
        << h(c[i]) << "</td>";
    o << "</tr>\n";
  }
  o << "</table>\n<p>period: mean of the board's timestamps and its error against 10 ms (lockstep: "
       "frames per wall second); jitter: standard deviation of the board period / of the host "
       "arrival intervals; p95: 95th percentile of the position error.</p>\n";
  if (!problems.empty()) o << "<p class=\"missing\">" << h(problems) << "</p>\n";

  for (size_t i = 0; i < sets.size(); ++i) set_section(o, out_dir, sets[i], plots[i]);
  o << "</body>\n</html>\n";
  plot::write_file_atomic((fs::path(out_dir) / "report.html").string(), o.str());
  return problems;
}

}  // namespace hc::hil::report
