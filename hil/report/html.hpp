// The HTML report of a HIL run (hil/report): out_dir/report.html with each set's plots.
#ifndef HC_HIL_REPORT_HTML_HPP
#define HC_HIL_REPORT_HTML_HPP

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hil/hil_result.hpp"

namespace hc::hil::report {

// out_dir/report.html (atomically) and the plots of each set in out_dir/<set>_<mode>/
// (draw_set_plots). A summary table on top, then each set's figures, tables and plots. Returns
// "" when every plot was drawn, else a message naming each plot that is missing and why (the
// report is written either way and says which plot is missing). The HTML loads nothing from the
// network: the plots are SVG files next to it, referenced by relative paths.
std::string write_html_report(const std::string& out_dir, const std::vector<SetResult>& sets,
                              const nlohmann::json& run_info);

}  // namespace hc::hil::report

#endif  // HC_HIL_REPORT_HTML_HPP
