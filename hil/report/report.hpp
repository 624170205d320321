// The outputs of a `hypercube hil` run (docs/hil.md "Reports"), from the results the harness
// collected (hil/hil_result.hpp), one unit per output: the check texts (text.hpp), the JSON
// summary (json.hpp), the JUnit XML (junit.hpp), the per-set frame log (frame_log.hpp), the plots
// (plots.hpp), the HTML report (html.hpp) and the console summary (console.hpp).
//
// Everything a run writes stays valid if the run is interrupted: summary.json, the JUnit XML and
// report.html are replaced atomically (write to a temporary name, rename), so the command calls
// write_summary() after every set and periodically during a long one (an unfinished set has
// complete = false); the frame log is written under its final name line by line, flushed after
// every line, so a crash keeps every frame logged so far.
#ifndef HC_HIL_REPORT_REPORT_HPP
#define HC_HIL_REPORT_REPORT_HPP

#include "hil/report/console.hpp"
#include "hil/report/frame_log.hpp"
#include "hil/report/html.hpp"
#include "hil/report/json.hpp"
#include "hil/report/junit.hpp"
#include "hil/report/plots.hpp"
#include "hil/report/text.hpp"

#endif  // HC_HIL_REPORT_REPORT_HPP
