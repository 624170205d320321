#include "hil/report/plots.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "hil/report/text.hpp"
#include "plot/plot.hpp"

namespace fs = std::filesystem;

namespace hc::hil::report {

namespace {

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
  const FrameRecord* prev = nullptr;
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
    plot::write_file_atomic(abs(name), text);
    return gp_str(abs(name));
  }
  Plot render(const std::string& title, const std::string& name, const std::string& script) const {
    Plot p{title, folder_ + "/" + name, "", false};
    std::string err;
    try {
      err = plot::gnuplot_svg(abs(name), script);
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
    return gp_text(r_.name + " (" + hil_mode_name(r_.mode) + "): " + what);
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
                        hil_mode_name(r_.mode), b.mean, b.std, b.min, b.max);
      host_title = fmt("host (%s): mean %.1f us, std %.1f us, min %.1f, max %.1f",
                       hil_mode_name(r_.mode), hs.mean, hs.std, hs.min, hs.max);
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

}  // namespace

std::vector<Plot> draw_set_plots(const std::string& out_dir, const SetResult& r) {
  return SetPlots(out_dir, r).draw();
}

}  // namespace hc::hil::report
