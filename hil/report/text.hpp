// The texts of a HIL run's report (hil/report): the checks of a set with their messages, shared
// by the JSON summary, the JUnit XML, the HTML report and the console; the summary table's cells;
// and the small formatting helpers the outputs share.
#ifndef HC_HIL_REPORT_TEXT_HPP
#define HC_HIL_REPORT_TEXT_HPP

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "hil/hil_result.hpp"

namespace hc::hil::report {

enum class Status { Pass, Fail, Skip };
const char* status_str(Status s);  // "pass", "fail", "skipped"

struct Check {
  std::string name;  // "bit_exact", "timing.period", ...
  Status status = Status::Pass;
  std::string message;
  std::string details;  // longer text (JUnit failure body)
};

// The checks of a set, in order: bit_exact, timing.period, timing.cycles, timing.underruns,
// accuracy, link, analog, complete; and "verdict" when the verdict fails but no check above
// names the failure (a failing verdict always shows as a failure).
std::vector<Check> checks(const SetResult& r);

// The set's verdict name; a set that did not finish and has no failure of its own reads
// "incomplete", never "pass".
const char* set_verdict_str(const SetResult& r);

// The summary table (console and HTML): its column heads, and one set's row.
const std::vector<std::string>& summary_heads();
std::vector<std::string> summary_row(const SetResult& r);

// "frame 123 field c0_x_um expected 1234 got 1240".
std::string divergence_text(const Divergence& d);
// Lost frames of a set counted by lost_reason (from its records).
std::map<std::string, size_t> lost_by_reason(const SetResult& r);
// The worst verdict by the exit-code order of hil/hil_result.hpp (link, mismatch, timing,
// accuracy, pass); Pass for no sets. A set that did not finish counts as link.
Verdict worst_verdict(const std::vector<SetResult>& sets);

// The folder name of a set's plots and frame log under the run's folder: "<set>_<mode>", with
// every character other than letters, digits, '.', '_' and '-' replaced by '_'.
std::string set_folder_name(const SetResult& r);

// printf into a std::string (at most 511 characters).
std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
// The current time, "2026-01-31T12:00:00Z".
std::string utc_now();
// Text escaped for XML and HTML, attribute values included (sim/xml_text.hpp).
std::string h(const std::string& s);

}  // namespace hc::hil::report

#endif  // HC_HIL_REPORT_TEXT_HPP
