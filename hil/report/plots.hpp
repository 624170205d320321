// The plots of a HIL run's sets (hil/report), drawn through gnuplot (plot/plot.hpp) as SVG files
// with their data files, for the HTML report.
#ifndef HC_HIL_REPORT_PLOTS_HPP
#define HC_HIL_REPORT_PLOTS_HPP

#include <string>
#include <vector>

#include "hil/hil_result.hpp"

namespace hc::hil::report {

struct Plot {
  std::string title;
  std::string file;      // relative to out_dir: "<set>_<mode>/period.svg"
  std::string missing;   // why it is not there (empty: drawn)
  bool no_data = false;  // not drawn because there is nothing to draw (not a failure)
};

// The plots of one set in out_dir/<set>_<mode>/ (the folder is created): frame-period histogram
// (board timestamps; host arrival intervals below), processing cycles per frame against the
// budget, the trajectory (XY) of the board's estimate against truth, the position-error
// histogram, and lost frames by reason where frames were lost or faults injected. A plot gnuplot
// could not draw comes back with `missing` saying why. Throws std::runtime_error (or
// std::filesystem::filesystem_error) when the folder or a data file cannot be written.
std::vector<Plot> draw_set_plots(const std::string& out_dir, const SetResult& r);

}  // namespace hc::hil::report

#endif  // HC_HIL_REPORT_PLOTS_HPP
