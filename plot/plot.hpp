// Plots through gnuplot (Debian's gnuplot-nox: pngcairo and SVG terminals), and atomic file
// writes: the output side shared by the commands (demo, analyze, calibrate, budget, sim, verify)
// and the HIL report (hil/report). Depends on nothing but the C++ library and a gnuplot on PATH.
#ifndef HC_PLOT_PLOT_HPP
#define HC_PLOT_PLOT_HPP

#include <string>

namespace hc::plot {

// Writes `text` to `path` through a temporary file in the same folder and a rename, so a crash
// never leaves a partial file under the final name. Throws std::runtime_error naming the path.
void write_file_atomic(const std::string& path, const std::string& text);

// Runs gnuplot on `script` (written next to `png` as png + ".gp"), time-limited to 30 s.
// Returns an empty string on success, else a message saying what failed and what to do.
std::string gnuplot_png(const std::string& png, const std::string& script);
// The same with gnuplot's SVG terminal.
std::string gnuplot_svg(const std::string& svg, const std::string& script);

}  // namespace hc::plot

#endif  // HC_PLOT_PLOT_HPP
