#include "tools/hil_report.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdarg>
#include <ctime>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "sim/xml_text.hpp"
#include "tools/plot.hpp"

namespace fs = std::filesystem;

namespace hc::tools {

namespace {

using hil::HilMode;
using hil::SetResult;
using hil::Verdict;

const char* mode_str(HilMode m) {
  return hil::hil_mode_name(m);
}
const char* verdict_str(Verdict v) {
  return hil::verdict_name(v);
}

// A set that did not finish never reads as a pass: still running, or the process was killed
// while it ran (an interrupted set has its link failure as its verdict).
const char* set_verdict_str(const SetResult& r) {
  return !r.complete && r.verdict == Verdict::Pass ? "incomplete" : verdict_str(r.verdict);
}

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// ---------------------------------------------------------------------------------------------
// The checks of a set: one list shared by the JUnit XML, the JSON, the HTML and the console.
// ---------------------------------------------------------------------------------------------
enum class Status { Pass, Fail, Skip };

const char* status_str(Status s) {
  return s == Status::Pass ? "pass" : s == Status::Fail ? "fail" : "skipped";
}

struct Check {
  std::string name;  // "bit_exact", "timing.period", ...
  Status status = Status::Pass;
  std::string message;
  std::string details;  // longer text (JUnit failure body)
};

std::string lost_reasons_text(const SetResult& r) {
  std::string s;
  for (const auto& [reason, n] : lost_by_reason(r)) {
    if (!s.empty()) s += ", ";
    s += reason + " " + std::to_string(n);
  }
  return s;
}

Check bit_exact_check(const SetResult& r) {
  Check c{"bit_exact", Status::Pass, "", ""};
  if (r.frames_mismatched > 0 || !r.divergences.empty()) {
    c.status = Status::Fail;
    c.message = fmt("%u of %u frames differ from the golden frames", r.frames_mismatched,
                    r.frames_compared);
    if (!r.divergences.empty()) c.message += "; first: " + divergence_text(r.divergences.front());
    for (const auto& d : r.divergences) c.details += divergence_text(d) + "\n";
  } else if (r.frames_compared == 0) {
    c.status = Status::Skip;
    c.message = "no frame received to compare (see the link check)";
  } else {
    c.message = fmt("%u of %u frames bit-exact", r.frames_exact, r.frames_compared);
  }
  return c;
}

std::vector<Check> timing_checks(const SetResult& r) {
  const auto& t = r.timing;
  std::vector<Check> out;
  Check p{"timing.period", Status::Pass, "", ""};
  if (!t.period_checked) {
    p.status = Status::Skip;
    p.message = std::string("frame period not checked in ") + mode_str(r.mode) +
                " mode (frames come as fast as the link allows)";
  } else {
    p.message = fmt(
        "mean period %.3f us (%+.4f %% off 10 ms, tolerance %.3f %%), std %.3f us, min %.3f us, "
        "max %.3f us over %zu periods of the board's timestamps (%zu with an underrun between "
        "left out); host arrival jitter std %.1f us, max %.1f us",
        t.period_mean_us, t.period_error_pct, t.period_tolerance_pct, t.period_std_us,
        t.period_min_us, t.period_max_us, t.periods, t.periods_excluded, t.host_jitter_std_us,
        t.host_jitter_max_us);
    if (!t.period_ok) {
      p.status = Status::Fail;
      p.message =
          (t.periods == 0 ? std::string("board clock: no consecutive frame pair to measure; ")
                          : std::string("board clock: period off 10 ms: ")) +
          p.message;
    }
  }
  out.push_back(p);

  Check c{"timing.cycles", Status::Pass, "", ""};
  c.message = fmt("max %u cycles per frame (mean %.1f), budget %u", t.cycles_max, t.cycles_mean,
                  t.cycles_budget);
  if (!t.cycles_ok) {
    c.status = Status::Fail;
    c.message = "processing over the budget: " + c.message;
  } else if (r.link.frames_received == 0 && t.cycles_max == 0) {
    c.status = Status::Skip;
    c.message = "no frame received";
  } else if (!t.cycles_judged) {
    // Real time, analog, or two blocks in flight: the cycles include the interrupts that hit
    // each frame's processing, so the harness reports them without judging them.
    c.status = Status::Skip;
    c.message = "not judged in this run (they include interrupts; see the notes): " + c.message;
  }
  out.push_back(c);

  Check u{"timing.underruns", Status::Pass, "", ""};
  u.message =
      fmt("%u frames flagged FIFO underrun, board counter %u", t.underruns, t.underrun_counter);
  if (!t.underrun_ok) {
    u.status = Status::Fail;
    u.message =
        "host starvation: the host did not keep the board's FIFO fed (the board's clock is "
        "judged apart, timing.period): " +
        u.message;
  } else if (r.mode != HilMode::Realtime) {
    u.status = Status::Skip;
    u.message = std::string("no real-time FIFO in ") + mode_str(r.mode) + " mode";
  }
  out.push_back(u);
  return out;
}

Check accuracy_check(const SetResult& r) {
  const auto& a = r.accuracy;
  Check c{"accuracy", Status::Pass, "", ""};
  const std::string figures = fmt(
      "carrier %d, %zu frames: p95 %.3f mm, sigma X %.3f mm, sigma Y %.3f mm, bias %.3f / %.3f mm, "
      "max %.3f mm",
      a.carrier, a.frames_used, a.p95_mm, a.sigma_x_mm, a.sigma_y_mm, a.bias_x_mm, a.bias_y_mm,
      a.max_mm);
  if (!a.ok) {
    c.status = Status::Fail;
    c.message = a.budget_mm ? fmt("p95 position error %.3f mm over the budget %.3f mm (", a.p95_mm,
                                  *a.budget_mm) +
                                  figures + ")"
                            : "accuracy failed: " + figures;
  } else if (!a.available) {
    c.status = Status::Skip;
    c.message = "no accuracy: the set has no ground truth or the carrier had no valid frame";
  } else if (!a.budget_mm) {
    c.status = Status::Skip;
    c.message = "the set states no accuracy budget; " + figures;
  } else {
    c.message = fmt("p95 %.3f mm within the budget %.3f mm; ", a.p95_mm, *a.budget_mm) + figures;
  }
  return c;
}

Check link_check(const SetResult& r) {
  const auto& l = r.link;
  Check c{"link", Status::Pass, "", ""};
  const std::string counts =
      fmt("%u blocks sent, %u frames received, %u lost (%u accounted for by the link counters)",
          l.blocks_sent, l.frames_received, l.frames_lost, l.frames_lost_accounted);
  const std::string reasons = lost_reasons_text(r);
  const bool failed = !l.ok || r.verdict == Verdict::Link || l.disconnected;
  if (failed) {
    c.status = Status::Fail;
    std::string why = l.failure;
    if (why.empty() && l.disconnected) why = "the link was disconnected";
    if (why.empty() && l.frames_lost > l.frames_lost_accounted)
      why = fmt("%u lost frames the link counters do not explain",
                l.frames_lost - l.frames_lost_accounted);
    if (why.empty() && l.frames_lost > 0 && !l.fault_injection)
      why = fmt("%u frames lost without fault injection", l.frames_lost);
    if (why.empty() && l.frames_damaged_past_crc > 0 && !l.fault_injection)
      why = fmt("%u FRAMEs damaged past the CRC-16 without fault injection",
                l.frames_damaged_past_crc);
    if (why.empty()) why = "link fault";
    c.message = why + "; " + counts;
  } else {
    c.message = counts;
  }
  if (!reasons.empty()) c.message += "; lost: " + reasons;
  if (l.frames_damaged_past_crc > 0)
    c.message +=
        fmt("; %u FRAMEs damaged past the CRC-16 (the re-run of the block gave the golden "
            "frame)",
            l.frames_damaged_past_crc);
  if (l.fault_injection)
    c.message += fmt("; %llu faults injected", static_cast<unsigned long long>(l.faults_injected));
  return c;
}

Check analog_check(const SetResult& r) {
  const auto& a = r.analog;
  Check c{"analog", Status::Pass, "", ""};
  if (r.mode != HilMode::Analog && !a.ran) {
    c.status = Status::Skip;
    c.message = std::string("analog mode only (this run: ") + mode_str(r.mode) + ")";
    return c;
  }
  c.message = fmt(
      "%llu conversions: %llu equal simavr's transfer of the injected mV, %llu the device model "
      "(max diff %d LSB); %llu of %llu frames equal the golden core on the traced codes",
      static_cast<unsigned long long>(a.conversions),
      static_cast<unsigned long long>(a.codes_equal_simavr_model),
      static_cast<unsigned long long>(a.codes_equal_device_model), a.max_abs_diff_device_lsb,
      static_cast<unsigned long long>(a.frames_exact_vs_traced_codes),
      static_cast<unsigned long long>(a.frames_compared));
  if (!a.ran) {
    c.status = Status::Fail;
    c.message = "analog run did not run" + (a.note.empty() ? std::string() : ": " + a.note);
  } else if (a.codes_equal_simavr_model != a.conversions ||
             a.frames_exact_vs_traced_codes != a.frames_compared) {
    c.status = Status::Fail;
  }
  if (a.ran && !a.note.empty()) c.message += "; " + a.note;
  return c;
}

std::vector<Check> checks(const SetResult& r) {
  std::vector<Check> out;
  out.push_back(bit_exact_check(r));
  for (auto& c : timing_checks(r)) out.push_back(c);
  out.push_back(accuracy_check(r));
  out.push_back(link_check(r));
  out.push_back(analog_check(r));
  Check done{"complete", Status::Pass, "the set's run finished", ""};
  if (!r.complete) {
    done.status = Status::Fail;
    done.message =
        fmt("the set's run did not finish (interrupted or still running after %zu blocks)",
            r.records.size());
  }
  out.push_back(done);
  // A failing verdict always shows as a failure, even if no check above names it.
  const bool any_failed =
      std::any_of(out.begin(), out.end(), [](const Check& c) { return c.status == Status::Fail; });
  if (r.verdict != Verdict::Pass && !any_failed) {
    out.push_back({"verdict", Status::Fail,
                   std::string("verdict ") + verdict_str(r.verdict) +
                       " but no check names the failure (see the notes)",
                   ""});
  }
  return out;
}

std::string case_prefix(const SetResult& r) {
  return "hil." + r.name + "." + mode_str(r.mode);
}

// ---------------------------------------------------------------------------------------------
// Escaping
// ---------------------------------------------------------------------------------------------
using sim::xml_escape;  // sim/xml_text.hpp

std::string h(const std::string& s) {
  return xml_escape(s, true);
}

// A string in a gnuplot script: single quotes, a quote doubled.
std::string gp_str(const std::string& s) {
  std::string o = "'";
  for (const char ch : s) {
    if (ch == '\'') o += '\'';
    if (ch == '\n' || ch == '\r') continue;
    o += ch;
  }
  return o + "'";
}

// Text for gnuplot's enhanced-text titles: its markup characters escaped, then a gnuplot string.
std::string gp_text(const std::string& s) {
  std::string o;
  for (const char ch : s) {
    if (std::string("_^@&{}\\~").find(ch) != std::string::npos) o += '\\';
    o += ch;
  }
  return gp_str(o);
}

// A CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string o = "\"";
  for (const char ch : s) {
    if (ch == '"') o += '"';
    o += ch;
  }
  return o + "\"";
}

// ---------------------------------------------------------------------------------------------
// JSON pieces
// ---------------------------------------------------------------------------------------------
nlohmann::json rx_json(const proto::RxCounters& c) {
  return {{"ok", c.ok},
          {"crc", c.crc},
          {"truncated", c.truncated},
          {"malformed", c.malformed},
          {"oversized", c.oversized},
          {"unknown_type", c.unknown_type},
          {"bad_length", c.bad_length}};
}

nlohmann::json status_json(const proto::StatusMsg& s) {
  return {{"uptime_ms", s.uptime_ms},
          {"mode", s.mode},
          {"eeprom_status", s.eeprom_status},
          {"fifo_level", s.fifo_level},
          {"frames_sent", s.frames_sent},
          {"blocks_received", s.blocks_received},
          {"max_cycles", s.max_cycles},
          {"rx",
           {{"ok", s.rx_ok},
            {"crc", s.rx_crc},
            {"truncated", s.rx_truncated},
            {"malformed", s.rx_malformed},
            {"oversized", s.rx_oversized},
            {"unknown_type", s.rx_unknown_type},
            {"bad_length", s.rx_bad_length}}},
          {"block_gaps", s.block_gaps},
          {"fifo_underruns", s.fifo_underruns},
          {"fifo_overflows", s.fifo_overflows},
          {"tx_drops", s.tx_drops}};
}

nlohmann::json divergence_json(const hil::Divergence& d) {
  return {{"frame", d.frame}, {"field", d.field}, {"expected", d.expected}, {"got", d.got}};
}

template <typename T>
nlohmann::json opt_json(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

// ---------------------------------------------------------------------------------------------
// Plot data
// ---------------------------------------------------------------------------------------------
struct Intervals {
  std::vector<double> board_us, host_us;
};

// Consecutive received frames (frame_index n and n + 1): board timestamp differences (the
// 32-bit microsecond clock's wrap handled) and host arrival differences.
Intervals intervals(const SetResult& r) {
  Intervals iv;
  const hil::FrameRecord* prev = nullptr;
  for (const auto& rec : r.records) {
    if (!rec.received) {
      prev = nullptr;
      continue;
    }
    if (prev && rec.frame_index == prev->frame_index + 1) {
      iv.board_us.push_back(static_cast<double>(
          static_cast<uint32_t>(rec.board.timestamp_us - prev->board.timestamp_us)));
      iv.host_us.push_back((rec.host_arrival_s - prev->host_arrival_s) * 1e6);
    }
    prev = &rec;
  }
  return iv;
}

struct Stats {
  double mean = 0, std = 0, min = 0, max = 0;
};

Stats stats(const std::vector<double>& v) {
  Stats st;
  if (v.empty()) return st;
  double sum = 0, sq = 0;
  for (const double x : v) sum += x;
  st.mean = sum / static_cast<double>(v.size());
  for (const double x : v) sq += (x - st.mean) * (x - st.mean);
  st.std = std::sqrt(sq / static_cast<double>(v.size()));
  st.min = *std::min_element(v.begin(), v.end());
  st.max = *std::max_element(v.begin(), v.end());
  return st;
}

// "center count" lines of a histogram over the data's range; the bin width is written to *width.
// Whole numbers over a range of at most 200 (the board's microsecond timestamps) get one bin each.
std::string histogram_dat(const std::vector<double>& v, double* width) {
  double lo = *std::min_element(v.begin(), v.end());
  double hi = *std::max_element(v.begin(), v.end());
  const bool whole = std::all_of(v.begin(), v.end(), [](double x) { return x == std::floor(x); }) &&
                     hi - lo <= 200;
  size_t bins = 0;
  if (whole) {
    lo -= 0.5;
    hi += 0.5;
    bins = static_cast<size_t>(hi - lo);
  } else {
    bins =
        std::clamp<size_t>(static_cast<size_t>(std::sqrt(static_cast<double>(v.size()))), 10, 60);
    if (!(hi > lo)) {
      const double half = lo != 0 ? std::fabs(lo) * 1e-3 : 0.5;
      lo -= half;
      hi += half;
    }
  }
  const double w = (hi - lo) / static_cast<double>(bins);
  std::vector<size_t> n(bins, 0);
  for (const double x : v) {
    const auto i = static_cast<size_t>((x - lo) / w);
    n[std::min(i, bins - 1)]++;
  }
  std::ostringstream o;
  o << std::setprecision(10);
  for (size_t i = 0; i < bins; ++i)
    o << lo + (static_cast<double>(i) + 0.5) * w << ' ' << n[i] << '\n';
  *width = w;
  return o.str();
}

struct Plot {
  std::string title;
  std::string file;      // relative to out_dir: "<set>_<mode>/period.svg"
  std::string missing;   // why it is not there (empty: drawn)
  bool no_data = false;  // not drawn because there is nothing to draw (not a failure)
};

class SetPlots {
 public:
  SetPlots(const std::string& out_dir, const SetResult& r)
      : out_dir_(out_dir), folder_(set_folder_name(r)), r_(r) {
    fs::create_directories(fs::path(out_dir_) / folder_);
  }

  std::vector<Plot> draw() {
    std::vector<Plot> plots;
    plots.push_back(period());
    plots.push_back(cycles());
    plots.push_back(trajectory());
    plots.push_back(position_error());
    if (r_.link.fault_injection || r_.link.frames_lost > 0) plots.push_back(lost());
    return plots;
  }

 private:
  std::string abs(const std::string& name) const {
    return fs::absolute(fs::path(out_dir_) / folder_ / name).string();
  }
  std::string data(const std::string& name, const std::string& text) const {
    write_file_atomic(abs(name), text);
    return gp_str(abs(name));
  }
  Plot render(const std::string& title, const std::string& name, const std::string& script) const {
    Plot p{title, folder_ + "/" + name, "", false};
    std::string err;
    try {
      err = gnuplot_svg(abs(name), script);
    } catch (const std::exception& e) {
      err = e.what();
    }
    if (!err.empty()) p.missing = err;
    return p;
  }
  Plot none(const std::string& title, const std::string& name, const std::string& why) const {
    return {title, folder_ + "/" + name, why, true};
  }
  std::string set_title(const std::string& what) const {
    return gp_text(r_.name + " (" + mode_str(r_.mode) + "): " + what);
  }

  Plot period() const {
    const std::string title = "Frame period";
    const Intervals iv = intervals(r_);
    if (iv.board_us.empty()) return none(title, "period.svg", "no two consecutive frames received");
    const auto& t = r_.timing;
    double wb = 0, wh = 0;
    const std::string board = data("period_board.dat", histogram_dat(iv.board_us, &wb));
    const std::string host = data("period_host.dat", histogram_dat(iv.host_us, &wh));
    // Real time: the harness's figures (the ones checked). Otherwise the period is not checked
    // and the titles give the plotted intervals' own statistics.
    std::string board_title, host_title;
    if (t.period_checked) {
      board_title = fmt("board: mean %.3f us (%+.4f %% off 10 ms), std %.3f us, min %.3f, max %.3f",
                        t.period_mean_us, t.period_error_pct, t.period_std_us, t.period_min_us,
                        t.period_max_us);
      host_title =
          fmt("host: jitter std %.1f us, max %.1f us (the host's scheduling, not the board)",
              t.host_jitter_std_us, t.host_jitter_max_us);
    } else {
      const Stats b = stats(iv.board_us), hs = stats(iv.host_us);
      board_title = fmt("board (%s, not checked): mean %.1f us, std %.1f us, min %.1f, max %.1f",
                        mode_str(r_.mode), b.mean, b.std, b.min, b.max);
      host_title = fmt("host (%s): mean %.1f us, std %.1f us, min %.1f, max %.1f",
                       mode_str(r_.mode), hs.mean, hs.std, hs.min, hs.max);
    }
    std::ostringstream s;
    s << "set multiplot layout 2,1 title " << set_title("frame period") << "\n"
      << "set style fill solid 0.6 border -1\nset grid\nset ylabel 'pairs of frames'\n"
      << "set xlabel 'board timestamp difference (us)'\nset title " << gp_text(board_title)
      << "\nplot " << board << " using 1:2:(" << wb
      << ") with boxes lc rgb '#1f77b4' title 'board timestamps'\n"
      << "set xlabel 'host arrival interval (us)'\nset title " << gp_text(host_title) << "\nplot "
      << host << " using 1:2:(" << wh
      << ") with boxes lc rgb '#ff7f0e' title 'host arrival intervals'\nunset multiplot\n";
    return render(title, "period.svg", s.str());
  }

  Plot cycles() const {
    const std::string title = "Processing cycles";
    std::ostringstream d;
    uint32_t mx = 0;
    for (const auto& rec : r_.records)
      if (rec.received) {
        d << rec.frame_index << ' ' << rec.board.cycles << '\n';
        mx = std::max(mx, rec.board.cycles);
      }
    if (d.str().empty()) return none(title, "cycles.svg", "no frame received");
    const std::string f = data("cycles.dat", d.str());
    const double top = 1.15 * static_cast<double>(std::max(mx, r_.timing.cycles_budget));
    std::ostringstream s;
    s << "set title "
      << set_title(
             fmt("processing cycles per frame (max %u, budget %u)", mx, r_.timing.cycles_budget))
      << "\nset grid\nset xlabel 'frame index'\nset ylabel 'CPU cycles'\nset yrange [0:" << top
      << "]\nset key bottom right\nplot " << f
      << " using 1:2 with lines lc rgb '#1f77b4' title 'cycles', " << r_.timing.cycles_budget
      << " with lines dt 2 lw 2 lc rgb '#d62728' title 'budget " << r_.timing.cycles_budget
      << "'\n";
    return render(title, "cycles.svg", s.str());
  }

  Plot trajectory() const {
    const std::string title = "Trajectory";
    const auto& a = r_.accuracy;
    const size_t n = std::min({a.x_m.size(), a.y_m.size(), a.x_ref_m.size(), a.y_ref_m.size()});
    if (!a.available || n == 0) return none(title, "trajectory.svg", "no accuracy data");
    std::ostringstream d;
    d << std::setprecision(10);
    for (size_t i = 0; i < n; ++i)
      d << a.x_m[i] * 1e3 << ' ' << a.y_m[i] * 1e3 << ' ' << a.x_ref_m[i] * 1e3 << ' '
        << a.y_ref_m[i] * 1e3 << '\n';
    const std::string f = data("trajectory.dat", d.str());
    std::ostringstream s;
    s << "set title "
      << set_title(fmt("trajectory, carrier %d (sigma X %.3f mm, sigma Y %.3f mm)", a.carrier,
                       a.sigma_x_mm, a.sigma_y_mm))
      << "\nset grid\nset size ratio -1\nset xlabel 'X (mm)'\nset ylabel 'Y (mm)'\nplot " << f
      << " using 1:2 with points pt 7 ps 0.5 lc rgb '#1f77b4' title 'board estimate', " << f
      << " using 3:4 with lines lw 1 lc rgb '#2ca02c' title 'truth'\n";
    return render(title, "trajectory.svg", s.str());
  }

  Plot position_error() const {
    const std::string title = "Position error";
    const auto& a = r_.accuracy;
    const size_t n = std::min({a.x_m.size(), a.y_m.size(), a.x_ref_m.size(), a.y_ref_m.size()});
    if (!a.available || n == 0) return none(title, "position_error.svg", "no accuracy data");
    std::vector<double> e(n);
    std::ostringstream xy;
    xy << std::setprecision(10);
    double emax = 0;
    for (size_t i = 0; i < n; ++i) {
      const double ex = (a.x_m[i] - a.x_ref_m[i]) * 1e3, ey = (a.y_m[i] - a.y_ref_m[i]) * 1e3;
      e[i] = std::hypot(ex, ey);
      emax = std::max(emax, e[i]);
      xy << (i < a.t_s.size() ? a.t_s[i] : static_cast<double>(i)) << ' ' << ex << ' ' << ey
         << '\n';
    }
    double w = 0;
    const std::string f = data("position_error.dat", histogram_dat(e, &w));
    const std::string fxy = data("position_error_xy.dat", xy.str());
    const double top = std::max({emax, a.p95_mm, a.budget_mm.value_or(0.0)}) * 1.1;
    std::ostringstream s;
    s << "set multiplot layout 2,1 title "
      << set_title(fmt("position error, carrier %d, %zu frames", a.carrier, n)) << "\n"
      << "set grid\nset style fill solid 0.6 border -1\nset xlabel 'Euclidean position error "
         "(mm)'\n"
      << "set ylabel 'frames'\nset xrange [0:" << top << "]\nset title "
      << gp_text(fmt("p95 %.3f mm", a.p95_mm) +
                 (a.budget_mm ? fmt(", budget %.3f mm", *a.budget_mm) : std::string(", no budget")))
      << "\nset arrow 1 from " << a.p95_mm << ", graph 0 to " << a.p95_mm
      << ", graph 1 nohead dt 2 lw 2 lc rgb '#1f77b4'\n"
      << "set label 1 'p95' at " << a.p95_mm << ", graph 0.95 offset 0.5,0\n";
    if (a.budget_mm) {
      s << "set arrow 2 from " << *a.budget_mm << ", graph 0 to " << *a.budget_mm
        << ", graph 1 nohead lw 2 lc rgb '#d62728'\nset label 2 'budget' at " << *a.budget_mm
        << ", graph 0.85 offset 0.5,0\n";
    }
    s << "plot " << f << " using 1:2:(" << w << ") with boxes lc rgb '#9467bd' notitle\n"
      << "unset arrow\nunset label\nset autoscale x\nset xlabel 'time (s)'\n"
      << "set ylabel 'error (mm)'\nset title "
      << gp_text(fmt("sigma X %.3f mm, sigma Y %.3f mm, bias %.3f / %.3f mm", a.sigma_x_mm,
                     a.sigma_y_mm, a.bias_x_mm, a.bias_y_mm))
      << "\nplot " << fxy << " using 1:2 with points pt 7 ps 0.3 lc rgb '#1f77b4' title 'X', "
      << fxy << " using 1:3 with points pt 7 ps 0.3 lc rgb '#ff7f0e' title 'Y'\n"
      << "unset multiplot\n";
    return render(title, "position_error.svg", s.str());
  }

  Plot lost() const {
    const std::string title = "Lost frames";
    const auto by = lost_by_reason(r_);
    if (by.empty()) return none(title, "lost.svg", "no frame lost");
    std::ostringstream d;
    for (const auto& [reason, n] : by) {
      std::string q = reason;
      std::replace(q.begin(), q.end(), '"', '\'');
      d << '"' << q << "\" " << n << '\n';
    }
    const std::string f = data("lost.dat", d.str());
    std::ostringstream s;
    s << "set title "
      << set_title(fmt("lost frames by reason (%u lost, %u accounted for)", r_.link.frames_lost,
                       r_.link.frames_lost_accounted))
      << "\nset grid y\nset style fill solid 0.6 border -1\nset boxwidth 0.6\nset ylabel 'frames'\n"
      << "set yrange [0:*]\nset xtics rotate by -20 noenhanced\n"
      << (by.size() <= 1 || std::max_element(
                                by.begin(), by.end(),
                                [](const auto& x, const auto& y) {
                                  return x.second < y.second;
                                })->second <= 10
              ? "set ytics 1\n"
              : "")
      << "plot " << f << " using 0:2:xtic(1) with boxes lc rgb '#d62728' notitle\n";
    return render(title, "lost.svg", s.str());
  }

  std::string out_dir_, folder_;
  const SetResult& r_;
};

// ---------------------------------------------------------------------------------------------
// Console / HTML cells
// ---------------------------------------------------------------------------------------------
struct Cells {
  std::string set, mode, verdict, bit_exact, period, jitter, cycles, sigma, p95, lost;
};

Cells cells(const SetResult& r) {
  Cells c;
  c.set = r.name;
  c.mode = mode_str(r.mode);
  c.verdict = std::string(set_verdict_str(r)) + (r.complete ? "" : "*");
  c.bit_exact = fmt("%u/%u", r.frames_exact, r.frames_compared);
  const auto& t = r.timing;
  if (t.period_checked && t.periods > 0) {
    c.period = fmt("%.2f us (%+.3f %%)", t.period_mean_us, t.period_error_pct);
    c.jitter = fmt("%.2f / %.0f us", t.period_std_us, t.host_jitter_std_us);
  } else if (t.period_checked) {
    c.period = "no periods";
    c.jitter = "-";
  } else {
    c.period = t.frames_per_wall_s > 0 ? fmt("- (%.0f frames/s)", t.frames_per_wall_s) : "-";
    c.jitter = "-";
  }
  c.cycles = fmt("%u/%u", t.cycles_max, t.cycles_budget) + (t.cycles_judged ? "" : " (not judged)");
  const auto& a = r.accuracy;
  if (a.available) {
    c.sigma = fmt("%.3f/%.3f", a.sigma_x_mm, a.sigma_y_mm);
    if (a.paper_sigma_x_mm || a.paper_sigma_y_mm) {
      c.sigma += " (paper " +
                 (a.paper_sigma_x_mm ? fmt("%.3f", *a.paper_sigma_x_mm) : std::string("-")) + "/" +
                 (a.paper_sigma_y_mm ? fmt("%.3f", *a.paper_sigma_y_mm) : std::string("-")) + ")";
    }
    c.p95 = fmt("%.3f", a.p95_mm) + "/" + (a.budget_mm ? fmt("%.3f", *a.budget_mm) : "-");
  } else {
    c.sigma = "-";
    c.p95 = "-";
  }
  c.lost = fmt("%u (%u)", r.link.frames_lost, r.link.frames_lost_accounted);
  return c;
}

const char* kHeads[] = {"set",
                        "mode",
                        "verdict",
                        "bit-exact",
                        "period (error)",
                        "jitter board/host",
                        "cycles max/budget",
                        "sigma X/Y mm",
                        "p95/budget mm",
                        "lost (accounted)"};

std::vector<std::string> cell_list(const Cells& c) {
  return {c.set,    c.mode,   c.verdict, c.bit_exact, c.period,
          c.jitter, c.cycles, c.sigma,   c.p95,       c.lost};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Public helpers
// ---------------------------------------------------------------------------------------------
std::string divergence_text(const hil::Divergence& d) {
  return "frame " + std::to_string(d.frame) + " field " + d.field + " expected " +
         std::to_string(d.expected) + " got " + std::to_string(d.got);
}

std::map<std::string, size_t> lost_by_reason(const hil::SetResult& r) {
  std::map<std::string, size_t> m;
  for (const auto& rec : r.records)
    if (!rec.received) ++m[rec.lost_reason.empty() ? "unknown" : rec.lost_reason];
  return m;
}

hil::Verdict worst_verdict(const std::vector<hil::SetResult>& sets) {
  std::vector<Verdict> v;
  for (const auto& s : sets)
    v.push_back(!s.complete && s.verdict == Verdict::Pass ? Verdict::Link : s.verdict);
  return static_cast<Verdict>(hil::exit_code(v));
}

std::string set_folder_name(const hil::SetResult& r) {
  std::string n = r.name.empty() ? std::string("set") : r.name;
  n += std::string("_") + mode_str(r.mode);
  for (char& ch : n) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '.' || ch == '_' || ch == '-';
    if (!ok) ch = '_';
  }
  if (n[0] == '.') n[0] = '_';
  return n;
}

// ---------------------------------------------------------------------------------------------
// JSON
// ---------------------------------------------------------------------------------------------
namespace {
// How the frames that differed from their golden frame came out of the re-run of their blocks.
nlohmann::json recheck_json(const SetResult& r) {
  size_t n[4] = {0, 0, 0, 0};
  for (const auto& rec : r.records) ++n[static_cast<size_t>(rec.recheck)];
  return {{"reproduced", n[static_cast<size_t>(hil::FrameRecord::Recheck::Reproduced)]},
          {"not_reproduced", n[static_cast<size_t>(hil::FrameRecord::Recheck::NotReproduced)]},
          {"no_answer", n[static_cast<size_t>(hil::FrameRecord::Recheck::NoAnswer)]}};
}
}  // namespace

nlohmann::json set_result_json(const hil::SetResult& r) {
  const auto& t = r.timing;
  const auto& a = r.accuracy;
  const auto& l = r.link;
  const auto& an = r.analog;
  const auto& b = r.board;

  nlohmann::json divs = nlohmann::json::array();
  for (const auto& d : r.divergences) divs.push_back(divergence_json(d));
  nlohmann::json lost = nlohmann::json::object();
  for (const auto& [reason, n] : lost_by_reason(r)) lost[reason] = n;
  nlohmann::json cs = nlohmann::json::object();
  for (const auto& c : checks(r))
    cs[c.name] = {{"status", status_str(c.status)}, {"message", c.message}};

  std::string build_id = b.build_id;
  return {
      {"name", r.name},
      {"dir", r.dir},
      {"mode", mode_str(r.mode)},
      {"port", r.port},
      {"verdict", set_verdict_str(r)},
      {"verdict_code", !r.complete && r.verdict == Verdict::Pass
                           ? nlohmann::json(nullptr)
                           : nlohmann::json(static_cast<int>(r.verdict))},
      {"complete", r.complete},
      {"blocks_recorded", r.records.size()},
      {"board",
       {{"firmware_version", b.firmware_version},
        {"build_id", build_id},
        {"protocol_version", b.hello.protocol_version},
        {"eeprom_status", b.eeprom_status},
        {"eeprom_status_code", b.hello.eeprom_status},
        {"mode_at_handshake", b.hello.mode},
        {"reset_flags", b.hello.reset_flags},
        {"max_block_codes", b.hello.max_block_codes},
        {"fifo_capacity", b.hello.fifo_capacity},
        {"handshake_s", b.handshake_s},
        {"hellos_sent", b.hellos_sent}}},
      {"bit_exact",
       {{"frames_compared", r.frames_compared},
        {"frames_exact", r.frames_exact},
        {"frames_mismatched", r.frames_mismatched},
        {"ok", r.frames_mismatched == 0 && r.divergences.empty()},
        {"first_divergence",
         r.divergences.empty() ? nlohmann::json(nullptr) : divergence_json(r.divergences.front())},
        {"divergences", divs},
        {"recheck", recheck_json(r)}}},
      {"timing",
       {{"period_checked", t.period_checked},
        {"periods", t.periods},
        {"period_mean_us", t.period_mean_us},
        {"period_std_us", t.period_std_us},
        {"period_min_us", t.period_min_us},
        {"period_max_us", t.period_max_us},
        {"period_error_pct", t.period_error_pct},
        {"period_tolerance_pct", t.period_tolerance_pct},
        {"host_jitter_std_us", t.host_jitter_std_us},
        {"host_jitter_max_us", t.host_jitter_max_us},
        {"cycles_max", t.cycles_max},
        {"cycles_mean", t.cycles_mean},
        {"cycles_budget", t.cycles_budget},
        {"periods_excluded", t.periods_excluded},
        {"failed", hil::timing_failures(t)},
        {"underruns", t.underruns},
        {"underrun_counter", t.underrun_counter},
        {"wall_s", t.wall_s},
        {"frames_per_wall_s", t.frames_per_wall_s},
        {"period_ok", t.period_ok},
        {"cycles_ok", t.cycles_ok},
        {"cycles_judged", t.cycles_judged},
        {"underrun_ok", t.underrun_ok}}},
      {"accuracy",
       {{"available", a.available},
        {"carrier", a.carrier},
        {"frames_used", a.frames_used},
        {"frames_excluded", a.frames_excluded},
        {"bias_x_mm", a.bias_x_mm},
        {"bias_y_mm", a.bias_y_mm},
        {"sigma_x_mm", a.sigma_x_mm},
        {"sigma_y_mm", a.sigma_y_mm},
        {"mean_mm", a.mean_mm},
        {"p95_mm", a.p95_mm},
        {"max_mm", a.max_mm},
        {"budget_mm", opt_json(a.budget_mm)},
        {"paper_sigma_x_mm", opt_json(a.paper_sigma_x_mm)},
        {"paper_sigma_y_mm", opt_json(a.paper_sigma_y_mm)},
        {"ok", a.ok}}},
      {"link",
       {{"blocks_sent", l.blocks_sent},
        {"frames_received", l.frames_received},
        {"frames_lost", l.frames_lost},
        {"frames_lost_accounted", l.frames_lost_accounted},
        {"frames_lost_unaccounted",
         l.frames_lost > l.frames_lost_accounted ? l.frames_lost - l.frames_lost_accounted : 0u},
        {"lost_by_reason", lost},
        {"host",
         {{"rx", rx_json(l.host.rx)},
          {"rx_dropped", l.host.rx_dropped()},
          {"board_seq_missing", l.host.board_seq_missing},
          {"board_seq_gaps", l.host.board_seq_gaps},
          {"board_seq_repeats", l.host.board_seq_repeats},
          {"retries", l.host.retries},
          {"naks", l.host.naks},
          {"bytes_sent", l.host.bytes_sent},
          {"bytes_received", l.host.bytes_received}}},
        {"board_status", l.board_status ? status_json(*l.board_status) : nlohmann::json(nullptr)},
        {"frames_damaged_past_crc", l.frames_damaged_past_crc},
        {"nak_fifo_full", l.nak_fifo_full},
        {"naks_other", l.naks_other},
        {"timeouts", l.timeouts},
        {"disconnected", l.disconnected},
        {"fault_injection", l.fault_injection},
        {"faults_injected", l.faults_injected},
        {"failure", l.failure},
        {"ok", l.ok}}},
      {"analog",
       {{"ran", an.ran},
        {"conversions", an.conversions},
        {"codes_equal_simavr_model", an.codes_equal_simavr_model},
        {"codes_equal_device_model", an.codes_equal_device_model},
        {"max_abs_diff_device_lsb", an.max_abs_diff_device_lsb},
        {"frames_exact_vs_traced_codes", an.frames_exact_vs_traced_codes},
        {"frames_compared", an.frames_compared},
        {"note", an.note}}},
      {"checks", cs},
      {"notes", r.notes},
  };
}

nlohmann::json run_summary_json(const std::vector<hil::SetResult>& sets,
                                const nlohmann::json& run_info) {
  nlohmann::json a = nlohmann::json::array();
  nlohmann::json counts = nlohmann::json::object();
  bool sets_complete = true;
  std::vector<hil::SetResult> done;  // the sets that finished, for the verdict so far
  for (const auto& s : sets) {
    a.push_back(set_result_json(s));
    const std::string v = set_verdict_str(s);
    counts[v] = counts.value(v, 0) + 1;
    sets_complete = sets_complete && s.complete;
    if (s.complete) done.push_back(s);
  }
  // Final only once the run says it finished; until then (a summary rewritten mid-run, or left
  // behind by a killed process) there is no verdict and no exit code, only the verdict so far.
  const bool finished = run_info.is_object() && run_info.contains("finished");
  const bool interrupted = run_info.is_object() && run_info.value("interrupted", false);
  const size_t planned =
      run_info.is_object() && run_info.contains("sets") && run_info["sets"].is_array()
          ? run_info["sets"].size()
          : sets.size();
  const bool complete = finished && !interrupted && sets_complete && sets.size() >= planned;
  Verdict w = worst_verdict(sets);
  // A run that ended without every set finished (interrupted, handshake failed, link died) is
  // a link failure, as `hypercube hil`'s exit code says.
  if (finished && !complete) w = Verdict::Link;
  nlohmann::json j = {
      {"format", "hypercube-hil-summary"},
      {"version", 1},
      {"written_at", utc_now()},
      {"run", run_info},
      {"complete", complete},
      {"finished", finished},
      {"verdict", finished ? verdict_str(w) : "incomplete"},
      {"exit_code", finished ? nlohmann::json(static_cast<int>(w)) : nlohmann::json(nullptr)},
      {"verdicts", counts},
      {"sets", a}};
  if (!finished) j["verdict_so_far"] = verdict_str(worst_verdict(done));
  return j;
}

void write_summary(const std::string& out_dir, const std::vector<hil::SetResult>& sets,
                   const nlohmann::json& run_info) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error("cannot create the folder " + out_dir + ": " + ec.message());
  write_file_atomic((fs::path(out_dir) / "summary.json").string(),
                    run_summary_json(sets, run_info).dump(2) + "\n");
}

// ---------------------------------------------------------------------------------------------
// JUnit
// ---------------------------------------------------------------------------------------------
std::string junit_xml(const std::vector<hil::SetResult>& sets) {
  size_t tests = 0, failures = 0, skipped = 0;
  double time = 0;
  std::ostringstream body;
  for (const auto& r : sets) {
    time += r.timing.wall_s;
    bool first = true;
    for (const auto& c : checks(r)) {
      ++tests;
      const std::string prefix = case_prefix(r);
      body << "    <testcase classname=\"" << h(prefix) << "\" name=\"" << h(prefix + "." + c.name)
           << "\" time=\"" << (first ? r.timing.wall_s : 0.0) << "\"";
      first = false;
      if (c.status == Status::Pass) {
        body << "/>\n";
        continue;
      }
      body << ">\n";
      if (c.status == Status::Fail) {
        ++failures;
        body << "      <failure type=\"" << h(c.name) << "\" message=\"" << h(c.message) << "\">"
             << xml_escape(c.details.empty() ? c.message : c.details, false) << "</failure>\n";
      } else {
        ++skipped;
        body << "      <skipped message=\"" << h(c.message) << "\"/>\n";
      }
      body << "    </testcase>\n";
    }
  }
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<testsuites name=\"hypercube hil\" tests=\"" << tests << "\" failures=\"" << failures
    << "\" errors=\"0\" skipped=\"" << skipped << "\" time=\"" << time << "\">\n"
    << "  <testsuite name=\"hil\" tests=\"" << tests << "\" failures=\"" << failures
    << "\" errors=\"0\" skipped=\"" << skipped << "\" time=\"" << time << "\" timestamp=\""
    << utc_now() << "\">\n"
    << body.str() << "  </testsuite>\n</testsuites>\n";
  return o.str();
}

void write_junit(const std::string& path, const std::vector<hil::SetResult>& sets) {
  write_file_atomic(path, junit_xml(sets));
}

// ---------------------------------------------------------------------------------------------
// FrameLog
// ---------------------------------------------------------------------------------------------
std::vector<std::string> frame_log_columns() {
  std::vector<std::string> c = {"frame_index",    "received",     "exact",         "lost_reason",
                                "host_arrival_s", "timestamp_us", "cycles",        "fifo_level",
                                "mode",           "frame_flags",  "heading_turns", "rx_crc",
                                "rx_framing",     "rx_rejected",  "block_gaps",    "fifo_underruns",
                                "tx_drops"};
  for (int k = 0; k < fw::kCarriers; ++k) {
    const std::string p = "c" + std::to_string(k) + "_";
    for (const char* f : {"flags", "s_phi_q29", "s_psi_q29", "x_um", "y_um"}) c.push_back(p + f);
  }
  return c;
}

std::string frame_log_line(const hil::FrameRecord& rec) {
  std::string s = std::to_string(rec.frame_index) + "," + (rec.received ? "1" : "0") + "," +
                  (rec.received && rec.exact ? "1" : "0") + "," + csv_field(rec.lost_reason) + ",";
  if (!rec.received) {
    // host_arrival_s and every board field empty: 16 board columns + 5 per carrier.
    s += std::string(12 + 5 * fw::kCarriers, ',');
    return s;
  }
  const auto& b = rec.board;
  s += fmt("%.6f", rec.host_arrival_s);
  for (const uint64_t v :
       {uint64_t{b.timestamp_us}, uint64_t{b.cycles}, uint64_t{b.fifo_level}, uint64_t{b.mode},
        uint64_t{b.frame_flags}, uint64_t{b.heading_turns}, uint64_t{b.rx_crc},
        uint64_t{b.rx_framing}, uint64_t{b.rx_rejected}, uint64_t{b.block_gaps},
        uint64_t{b.fifo_underruns}, uint64_t{b.tx_drops}})
    s += "," + std::to_string(v);
  for (int k = 0; k < fw::kCarriers; ++k) {
    const auto& c = b.carrier[k];
    s += "," + std::to_string(c.flags) + "," + std::to_string(c.s_phi_q29) + "," +
         std::to_string(c.s_psi_q29) + "," + std::to_string(c.x_um) + "," + std::to_string(c.y_um);
  }
  return s;
}

namespace {

// One CSV line split at commas outside double quotes ("" inside quotes is a quote).
std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> f(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quoted) {
      if (ch == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        f.back() += '"';
        ++i;
      } else if (ch == '"') {
        quoted = false;
      } else {
        f.back() += ch;
      }
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      f.emplace_back();
    } else {
      f.back() += ch;
    }
  }
  return f;
}

}  // namespace

std::vector<hil::FrameRecord> parse_frame_log(const std::string& text, const std::string& origin) {
  const std::vector<std::string> cols = frame_log_columns();
  std::vector<hil::FrameRecord> out;
  std::istringstream in(text);
  std::string line;
  size_t line_no = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> f = split_csv_line(line);
    const std::string at = origin + ":" + std::to_string(line_no) + ": ";
    if (!header) {
      if (f != cols)
        throw std::invalid_argument(at + "not a frame log of `hypercube hil` (its header is " +
                                    line.substr(0, 60) + "...)");
      header = true;
      continue;
    }
    if (f.size() != cols.size())
      throw std::invalid_argument(at + std::to_string(f.size()) + " fields, the header has " +
                                  std::to_string(cols.size()));
    auto num = [&](size_t c, int64_t lo, int64_t hi) {
      int64_t v = 0;
      const char* b = f[c].data();
      const char* e = b + f[c].size();
      const auto r = std::from_chars(b, e, v);
      if (f[c].empty() || r.ec != std::errc() || r.ptr != e || v < lo || v > hi)
        throw std::invalid_argument(at + "column " + std::to_string(c + 1) + " '" + cols[c] +
                                    "': '" + f[c] + "' is not an integer in [" +
                                    std::to_string(lo) + ", " + std::to_string(hi) + "]");
      return v;
    };
    hil::FrameRecord r;
    r.frame_index = static_cast<uint32_t>(num(0, 0, UINT32_MAX));
    r.received = num(1, 0, 1) == 1;
    r.lost_reason = f[3];
    if (r.received) {
      r.exact = num(2, 0, 1) == 1;
      r.board.timestamp_us = static_cast<uint32_t>(num(5, 0, UINT32_MAX));
      r.board.heading_turns = static_cast<uint32_t>(num(10, 0, UINT32_MAX));
      for (int k = 0; k < fw::kCarriers; ++k) {
        const size_t c0 = 17 + 5 * static_cast<size_t>(k);
        auto& c = r.board.carrier[k];
        c.flags = static_cast<uint8_t>(num(c0, 0, 255));
        c.s_phi_q29 = static_cast<int32_t>(num(c0 + 1, INT32_MIN, INT32_MAX));
        c.s_psi_q29 = static_cast<int32_t>(num(c0 + 2, INT32_MIN, INT32_MAX));
        c.x_um = static_cast<int32_t>(num(c0 + 3, INT32_MIN, INT32_MAX));
        c.y_um = static_cast<int32_t>(num(c0 + 4, INT32_MIN, INT32_MAX));
      }
    }
    out.push_back(r);
  }
  if (!header) throw std::invalid_argument(origin + ": empty, not a frame log of `hypercube hil`");
  return out;
}

std::string frame_log_path(const std::string& out_dir, const hil::SetResult& r) {
  const fs::path d = fs::path(out_dir) / set_folder_name(r);
  std::error_code ec;
  fs::create_directories(d, ec);
  if (ec) throw std::runtime_error("cannot create the folder " + d.string() + ": " + ec.message());
  return (d / "frames.csv").string();
}

FrameLog::FrameLog(const std::string& path) : path_(path) {
  f_ = std::fopen(path.c_str(), "w");
  if (!f_)
    throw std::runtime_error("cannot create the frame log " + path +
                             ": check the folder exists and is writable");
  std::string head;
  for (const auto& c : frame_log_columns()) head += (head.empty() ? "" : ",") + c;
  head += "\n";
  if (std::fputs(head.c_str(), f_) < 0 || std::fflush(f_) != 0)
    throw std::runtime_error("write failed for the frame log " + path + " (disk full?)");
}

FrameLog::~FrameLog() {
  close();
}

void FrameLog::add(const hil::FrameRecord& rec) {
  if (!f_) throw std::runtime_error("frame log " + path_ + " written after close()");
  const std::string line = frame_log_line(rec) + "\n";
  if (std::fputs(line.c_str(), f_) < 0 || std::fflush(f_) != 0)
    throw std::runtime_error("write failed for the frame log " + path_ + " (disk full?)");
  ++lines_;
}

void FrameLog::close() {
  if (f_) std::fclose(f_);
  f_ = nullptr;
}

// ---------------------------------------------------------------------------------------------
// HTML
// ---------------------------------------------------------------------------------------------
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
  o << "<section id=\"" << h(id) << "\">\n<h2>" << h(r.name) << " (" << mode_str(r.mode)
    << "): <span class=\"v-" << set_verdict_str(r) << "\">" << set_verdict_str(r) << "</span>"
    << (r.complete ? "" : " <span class=\"warn\">(unfinished)</span>") << "</h2>\n";
  o << "<p>" << h(r.dir) << " on " << h(r.port) << "; firmware " << h(r.board.firmware_version)
    << " build " << h(r.board.build_id) << ", " << h(r.board.eeprom_status) << ".</p>\n";

  // The frame log where frame_log_path() puts it, or beside the report as <set>_<mode>.frames.csv.
  for (const std::string& log :
       {id + "/frames.csv", r.name + "_" + mode_str(r.mode) + ".frames.csv"}) {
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

std::string write_html_report(const std::string& out_dir, const std::vector<hil::SetResult>& sets,
                              const nlohmann::json& run_info) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error("cannot create the folder " + out_dir + ": " + ec.message());

  std::vector<std::vector<Plot>> plots;
  std::string problems;
  for (const auto& r : sets) {
    try {
      plots.push_back(SetPlots(out_dir, r).draw());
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
    << "<title>hypercube hil: " << verdict_str(w) << "</title>\n<style>\n"
    << kCss << "</style>\n</head>\n<body>\n<h1>hypercube hil: <span class=\"v-" << verdict_str(w)
    << "\">" << verdict_str(w) << "</span> (exit " << static_cast<int>(w) << ")</h1>\n";
  if (!complete)
    o << "<p class=\"warn\">The run is unfinished (still running or interrupted): sets marked * "
         "did not complete.</p>\n";
  o << "<p>Written " << utc_now() << ".</p>\n<table class=\"kv\">\n";
  if (run_info.is_object())
    for (const auto& [k, v] : run_info.items()) kv_row(o, k, json_text(v));
  o << "</table>\n";

  o << "<h2>Summary</h2>\n<table class=\"summary\"><tr>";
  for (const char* head : kHeads) o << "<th>" << h(head) << "</th>";
  o << "</tr>\n";
  for (const auto& r : sets) {
    const auto c = cell_list(cells(r));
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
  write_file_atomic((fs::path(out_dir) / "report.html").string(), o.str());
  return problems;
}

// ---------------------------------------------------------------------------------------------
// Console
// ---------------------------------------------------------------------------------------------
void print_summary(std::ostream& os, const std::vector<hil::SetResult>& sets) {
  std::vector<std::vector<std::string>> rows;
  rows.emplace_back(std::begin(kHeads), std::end(kHeads));
  for (const auto& r : sets) rows.push_back(cell_list(cells(r)));
  std::vector<size_t> width(rows[0].size(), 0);
  for (const auto& row : rows)
    for (size_t i = 0; i < row.size(); ++i) width[i] = std::max(width[i], row[i].size());
  for (const auto& row : rows) {
    std::string line;
    for (size_t i = 0; i < row.size(); ++i) {
      line += row[i];
      if (i + 1 < row.size()) line += std::string(width[i] - row[i].size() + 2, ' ');
    }
    os << line << "\n";
  }
  bool unfinished = false;
  for (const auto& r : sets) unfinished = unfinished || !r.complete;
  if (unfinished) os << "* unfinished: the set's run was interrupted or is still running\n";

  std::map<std::string, size_t> counts;
  for (const auto& r : sets) {
    ++counts[set_verdict_str(r)];
    for (const auto& c : checks(r)) {
      if (c.status != Status::Fail || c.name == "complete") continue;
      os << r.name << " " << mode_str(r.mode) << ": " << c.name << ": " << c.message << "\n";
    }
  }
  const Verdict w = worst_verdict(sets);
  std::string tally;
  for (const auto& [v, n] : counts)
    tally += (tally.empty() ? "" : ", ") + std::to_string(n) + " " + v;
  os << "hil: " << sets.size() << (sets.size() == 1 ? " set" : " sets")
     << (tally.empty() ? "" : ": " + tally) << "; verdict " << verdict_str(w) << " (exit "
     << static_cast<int>(w) << ")\n";
}

}  // namespace hc::tools
