// HilReport: the outputs of a `hypercube hil` run (docs/hil.md "Reports"), from the results the
// harness collected (hil/hil_result.hpp): the JSON summary, the JUnit XML, the per-set frame log
// (CSV), the HTML report with its plots, and the console summary.
//
// Everything a run writes stays valid if the run is interrupted: summary.json, the JUnit XML and
// report.html are replaced atomically (write to a temporary name, rename), so the harness calls
// write_summary() after every set and periodically during a long one (an unfinished set has
// complete = false); the frame log is written under its final name line by line, flushed after
// every line, so a crash keeps every frame logged so far.
#ifndef HC_TOOLS_HIL_REPORT_HPP
#define HC_TOOLS_HIL_REPORT_HPP

#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "hil/hil_result.hpp"

namespace hc::tools {

// Every figure of one set: bit-exact counts and the first divergences, timing, accuracy, link
// accounting (host decoder, board STATUS, NAKs, retries, faults injected, lost frames by reason),
// the analog results, verdict and complete flag. Not the per-frame arrays (records, the
// accuracy's trajectories): the frame log and the plots have those.
nlohmann::json set_result_json(const hil::SetResult& r);

// {"format": "hypercube-hil-summary", "version": 1, "run": run_info, "sets": [...],
//  "finished", "complete", "verdict", "exit_code", "verdicts": {name: n}}. run_info is the
// caller's (command line, firmware ELF or port, host, start time, "sets" planned, "finished"
// once the run ended, "interrupted"), copied as is. Until run_info has "finished" the summary is
// a progress record: "verdict" is "incomplete", "exit_code" null, "verdict_so_far" the worst of
// the finished sets. Then "verdict" and "exit_code" are the worst set's, or link when not every
// planned set finished. A set that did not finish and has no failure of its own reads
// "incomplete" (verdict_code null), never "pass".
nlohmann::json run_summary_json(const std::vector<hil::SetResult>& sets,
                                const nlohmann::json& run_info);

// out_dir/summary.json (run_summary_json), atomically; creates out_dir if needed. Throws
// std::runtime_error naming the path if it cannot be written.
void write_summary(const std::string& out_dir, const std::vector<hil::SetResult>& sets,
                   const nlohmann::json& run_info);

// JUnit XML at `path`, atomically: one <testsuite name="hil">, per set the testcases
// hil.<set>.<mode>.{bit_exact, timing.period, timing.cycles, timing.underruns, accuracy, link,
// analog, complete}; a failed check has a <failure> whose message names the first divergence, the
// timing figure, the error against the budget or the link fault; a check that does not apply
// (period in lockstep, accuracy without truth or budget, analog outside analog mode) is
// <skipped> with the reason.
std::string junit_xml(const std::vector<hil::SetResult>& sets);
void write_junit(const std::string& path, const std::vector<hil::SetResult>& sets);

// The per-set CSV of every block sent, one line per FrameRecord, flushed line by line under its
// final name (readable at any time, a crash keeps every line so far). Columns: kFrameLogColumns.
// A lost frame has received = 0, its lost_reason (quoted when it holds a comma, quote or line
// break) and empty board fields.
class FrameLog {
 public:
  // Creates (truncates) `path` and writes the header line. Throws std::runtime_error naming the
  // path if it cannot be created.
  explicit FrameLog(const std::string& path);
  ~FrameLog();
  FrameLog(const FrameLog&) = delete;
  FrameLog& operator=(const FrameLog&) = delete;

  // Appends one line and flushes it. Throws std::runtime_error if the write fails (disk full)
  // or the log was closed.
  void add(const hil::FrameRecord& rec);
  void close();
  size_t lines() const { return lines_; }  // frames written (header not counted)
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  size_t lines_ = 0;
};

// Where a set's frame log goes: out_dir/<set>_<mode>/frames.csv, beside its plots (the folder is
// created). The HTML report links a set's frame log from its section when it is there, or at
// out_dir/<set>_<mode>.frames.csv.
std::string frame_log_path(const std::string& out_dir, const hil::SetResult& r);

// The header line's columns, in order.
std::vector<std::string> frame_log_columns();
// A frame log read back (`hypercube analyze LOG --set SET`): one record per line, the board's
// fields of received frames (frame_index, heading, per carrier flags, sums, X, Y). Throws
// std::invalid_argument "origin:line: ..." for a header that is not the frame log's, a wrong
// field count or a field that is not an integer in its range.
std::vector<hil::FrameRecord> parse_frame_log(const std::string& text, const std::string& origin);
// One CSV line (without the line end) for a record.
std::string frame_log_line(const hil::FrameRecord& rec);

// out_dir/report.html (atomically) and the plots of each set in out_dir/<set>_<mode>/ (SVG through
// gnuplot, with their data files): frame-period histogram (board timestamps; host arrival
// intervals below), processing cycles per frame against the budget, the trajectory (XY) of the
// board's estimate against truth, the position-error histogram, and lost frames by reason where
// frames were lost. A summary table on top, then each set's figures, tables and plots. Returns
// "" when every plot was drawn, else a message naming each plot that is missing and why (the
// report is written either way and says which plot is missing). The HTML loads nothing from the
// network: the plots are SVG files next to it, referenced by relative paths.
std::string write_html_report(const std::string& out_dir, const std::vector<hil::SetResult>& sets,
                              const nlohmann::json& run_info);

// The folder name of a set's plots under out_dir: "<set>_<mode>", with every character other
// than letters, digits, '.', '_' and '-' replaced by '_'.
std::string set_folder_name(const hil::SetResult& r);

// The console summary printed at the end: a table, one line per set (verdict, bit-exact n/N,
// period mean and error %, jitter, max cycles / budget, sigma X/Y beside the paper's, p95 vs
// budget, frames lost / accounted), then for each failing set what failed ("frame 123 field
// c0_x_um expected 1234 got 1240", the timing figure, the link fault), then the worst verdict.
void print_summary(std::ostream& os, const std::vector<hil::SetResult>& sets);

// "frame 123 field c0_x_um expected 1234 got 1240".
std::string divergence_text(const hil::Divergence& d);
// Lost frames of a set counted by lost_reason (from its records).
std::map<std::string, size_t> lost_by_reason(const hil::SetResult& r);
// The worst verdict by the exit-code order of hil/hil_result.hpp (link, mismatch, timing,
// accuracy, pass); Pass for no sets. A set that did not finish counts as link.
hil::Verdict worst_verdict(const std::vector<hil::SetResult>& sets);

}  // namespace hc::tools

#endif  // HC_TOOLS_HIL_REPORT_HPP
