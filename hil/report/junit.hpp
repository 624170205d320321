// The JUnit XML of a HIL run (hil/report), for CI.
#ifndef HC_HIL_REPORT_JUNIT_HPP
#define HC_HIL_REPORT_JUNIT_HPP

#include <string>
#include <vector>

#include "hil/hil_result.hpp"

namespace hc::hil::report {

// One <testsuite name="hil">, per set the testcases hil.<set>.<mode>.{bit_exact, timing.period,
// timing.cycles, timing.underruns, accuracy, link, analog, complete}; a failed check has a
// <failure> whose message names the first divergence, the timing figure, the error against the
// budget or the link fault; a check that does not apply (period in lockstep, accuracy without
// truth or budget, analog outside analog mode) is <skipped> with the reason.
std::string junit_xml(const std::vector<SetResult>& sets);
// junit_xml at `path`, atomically. Throws std::runtime_error naming the path.
void write_junit(const std::string& path, const std::vector<SetResult>& sets);

}  // namespace hc::hil::report

#endif  // HC_HIL_REPORT_JUNIT_HPP
