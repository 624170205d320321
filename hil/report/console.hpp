// The console summary of a HIL run (hil/report), printed at its end.
#ifndef HC_HIL_REPORT_CONSOLE_HPP
#define HC_HIL_REPORT_CONSOLE_HPP

#include <ostream>
#include <vector>

#include "hil/hil_result.hpp"

namespace hc::hil::report {

// A table, one line per set (verdict, bit-exact n/N, period mean and error %, jitter, max cycles
// / budget, sigma X/Y beside the paper's, p95 vs budget, frames lost / accounted), then for each
// failing set what failed ("frame 123 field c0_x_um expected 1234 got 1240", the timing figure,
// the link fault), then the worst verdict.
void print_summary(std::ostream& os, const std::vector<SetResult>& sets);

}  // namespace hc::hil::report

#endif  // HC_HIL_REPORT_CONSOLE_HPP
