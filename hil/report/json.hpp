// The JSON summary of a HIL run (hil/report): summary.json, rewritten atomically after every set
// and periodically during a long one, so that an interrupted run leaves a valid progress record.
#ifndef HC_HIL_REPORT_JSON_HPP
#define HC_HIL_REPORT_JSON_HPP

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hil/hil_result.hpp"

namespace hc::hil::report {

// Every figure of one set: bit-exact counts and the first divergences, timing, accuracy, link
// accounting (host decoder, board STATUS, NAKs, retries, faults injected, lost frames by reason),
// the analog results, verdict and complete flag. Not the per-frame arrays (records, the
// accuracy's trajectories): the frame log and the plots have those.
nlohmann::json set_result_json(const SetResult& r);

// {"format": "hypercube-hil-summary", "version": 1, "run": run_info, "sets": [...],
//  "finished", "complete", "verdict", "exit_code", "verdicts": {name: n}}. run_info is the
// caller's (command line, firmware ELF or port, host, start time, "sets" planned, "finished"
// once the run ended, "interrupted"), copied as is. Until run_info has "finished" the summary is
// a progress record: "verdict" is "incomplete", "exit_code" null, "verdict_so_far" the worst of
// the finished sets. Then "verdict" and "exit_code" are the worst set's, or link when not every
// planned set finished. A set that did not finish and has no failure of its own reads
// "incomplete" (verdict_code null), never "pass".
nlohmann::json run_summary_json(const std::vector<SetResult>& sets, const nlohmann::json& run_info);

// out_dir/summary.json (run_summary_json), atomically; creates out_dir if needed. Throws
// std::runtime_error naming the path if it cannot be written.
void write_summary(const std::string& out_dir, const std::vector<SetResult>& sets,
                   const nlohmann::json& run_info);

}  // namespace hc::hil::report

#endif  // HC_HIL_REPORT_JSON_HPP
