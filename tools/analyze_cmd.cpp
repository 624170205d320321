// `hypercube analyze`: accuracy of a vector set's frames, or of a recorded run, against ground
// truth (sim/analyze.hpp computes; this file reads the inputs, prints the table, writes the JSON
// summary, the plot data and the plots). docs/analyze.md.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <sstream>

#include "hil/harness.hpp"
#include "hil/recording.hpp"
#include "hil/report/frame_log.hpp"
#include "hil/stimulus.hpp"
#include "plot/plot.hpp"
#include "sim/analyze.hpp"
#include "sim/calibrate.hpp"
#include "sim/frames.hpp"
#include "sim/input_file.hpp"
#include "sim/vector_set.hpp"
#include "tools/command.hpp"
#include "tools/mocap_options.hpp"
#include "tools/numeric_options.hpp"

namespace fs = std::filesystem;

namespace hc::tools {

namespace {

struct AnalyzeOpts {
  std::string input;
  std::string out;
  int carrier = -1;
  std::string calibration;
  std::string set;  // the vector set a hil frame log ran
  std::string format = "png";
  double budget_mm = -1;
  double max_lag_s = 2.0;
  size_t bins = 0;
  MocapOpts mocap;
};

std::string read_text(const std::string& path) {
  try {
    return sim::read_input_file(path, "recorded run");
  } catch (const sim::InputFileError& e) {
    throw sim::AnalyzeError(e.what());
  }
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// Input 1: a vector set folder (frames.csv against truth.csv), optionally with its frames
// recomputed under another calibration.
sim::Analysis load_vector_set(const AnalyzeOpts& o, const sim::AnalyzeOptions& ao) {
  const vec::VectorSet set(o.input);
  for (const auto& w : set.warnings())
    std::fprintf(stderr, "hypercube analyze: note: %s\n", w.c_str());
  if (!set.has("frames") || !set.manifest().contains("firmware"))
    throw sim::AnalyzeError(o.input +
                            ": the set has no frames stream (made before frames.csv existed); "
                            "regenerate it with `hypercube gen`");
  sim::FirmwareSetup fw =
      sim::firmware_setup_from_json(set.manifest().at("firmware"), o.input + "/manifest.json");
  vec::Table frames = set.load("frames");
  const vec::Table truth = set.load("truth");
  bool recomputed = false;
  if (!o.calibration.empty()) {
    const sim::CalibrationFile cal = sim::load_calibration_file(o.calibration);
    sim::apply_calibration(cal, fw.config);
    std::fprintf(stderr, "hypercube analyze: re-running the firmware core on %s with %s\n",
                 o.input.c_str(), o.calibration.c_str());
    const vec::Table adc = set.load("adc");
    const auto rows = sim::recompute_frames(fw.config, adc, frames);
    vec::Table t;
    t.columns = frames.columns;
    for (const auto& r : rows) t.data.insert(t.data.end(), r.begin(), r.end());
    frames = std::move(t);
    fw.calibration_source = o.calibration;
    recomputed = true;
  }
  sim::Analysis a = sim::analyze_vector_set(frames, truth, fw, o.carrier, ao, o.input);
  a.recomputed = recomputed;
  const auto& sc = set.manifest().value("scenario", nlohmann::json::object());
  if (sc.is_object() && sc.contains("name") && sc["name"].is_string()) a.scenario = sc["name"];
  return a;
}

// Input 3: the board's frames that `hypercube hil` logged for a set (<set>_<mode>.frames.csv), or
// a recording of `hypercube record --drive SET`, against that set's truth: the statistics of the
// run's accuracy check (hil::board_frame_tables).
sim::Analysis load_frame_log(const std::string& text, const AnalyzeOpts& o,
                             const sim::AnalyzeOptions& ao) {
  const hil::Stimulus st = hil::load_stimulus(o.set);
  std::vector<hil::FrameRecord> records;
  const auto& rc = hil::recording_columns();
  if (text.rfind(rc[0] + "," + rc[1] + ",", 0) == 0) {
    // A recording of `hypercube record --drive SET`: live frame n is set frame n.
    for (const sim::SensorFrame& f : hil::parse_recording(text, o.input).frames) {
      hil::FrameRecord r;
      r.frame_index = f.frame_index;
      r.received = true;
      r.board.frame_index = f.frame_index;
      r.board.heading_turns = f.heading_turns;
      for (size_t k = 0; k < 2; ++k) {
        r.board.carrier[k].flags = f.flags[k];
        r.board.carrier[k].s_phi_q29 = f.s_phi_q29[k];
        r.board.carrier[k].s_psi_q29 = f.s_psi_q29[k];
        r.board.carrier[k].x_um = f.x_um[k];
        r.board.carrier[k].y_um = f.y_um[k];
      }
      records.push_back(r);
    }
  } else {
    try {
      records = hil::report::parse_frame_log(text, o.input);
    } catch (const std::invalid_argument& e) {
      throw sim::AnalyzeError(e.what());
    }
  }
  size_t lost = 0;
  for (const auto& r : records) lost += r.received ? 0 : 1;
  vec::Table frames, truth;
  hil::board_frame_tables(records, st, &frames, &truth);
  sim::Analysis a = sim::analyze_vector_set(frames, truth, st.setup, o.carrier, ao, o.input);
  a.notes.push_back(std::to_string(records.size() - lost) +
                    " frames of the board against the "
                    "truth of " +
                    o.set + (lost ? ", " + std::to_string(lost) + " lost left out" : ""));
  return a;
}

// Input 4: a recording of `hypercube record` against a motion-capture export, aligned in time
// (sim/mocap.hpp): each carrier with an LED given, its frames against the mocap's positions.
sim::Analysis load_recording_with_mocap(const AnalyzeOpts& o, const sim::AnalyzeOptions& ao) {
  const AlignedRun r = load_aligned_run(o.input, o.mocap);
  print_alignment(r, o.mocap.file);
  sim::Analysis a;
  a.kind = "recording_mocap";
  a.source = o.input;
  a.options = ao;
  for (int k = 0; k < 2; ++k) {
    if (!r.leds[static_cast<size_t>(k)] || (o.carrier >= 0 && o.carrier != k)) continue;
    sim::Track t =
        sim::mocap_analysis_track(r.rec.frames, r.mocap, r.align, k,
                                  *r.leds[static_cast<size_t>(k)], sim::AlignOptions().max_gap_s);
    if (t.used() < 2) {
      a.skipped.push_back(std::move(t));
      continue;
    }
    a.stats.push_back(sim::analyze_track(t, ao));
    a.tracks.push_back(std::move(t));
  }
  if (a.tracks.empty())
    throw sim::AnalyzeError(o.input + ": no carrier with an LED given has 2 usable frames");
  a.notes.push_back("reference: " + o.mocap.file + " aligned (" + r.align.drift_note + ")");
  return a;
}

void print_table(const sim::Analysis& a) {
  std::printf("analyze %s (%s%s%s)\n", a.source.c_str(),
              a.kind == "vector_set" ? "vector set " : "recorded run",
              a.scenario.empty() ? "" : a.scenario.c_str(),
              a.calibration.empty() ? "" : (", calibration " + a.calibration).c_str());
  std::printf(
      "errors in mm; sigma = sample std (N-1) about the bias; RMS 2-D = sqrt(mean(ex^2+ey^2));\n"
      "p95 = 95th percentile of the Euclidean error, nearest rank; tau = first lag with "
      "r < 1/e\n");
  std::printf("%-9s %6s %6s %8s %8s %8s %8s %8s %8s %8s %8s %7s %7s\n", "track", "used", "excl",
              "mean", "sigmaX", "sigmaY", "biasX", "biasY", "RMS", "p95", "max", "tauX_s",
              "tauY_s");
  auto tau = [](const sim::Autocorrelation& c) {
    if (c.correlation_time_s) return fmt("%7.2f", *c.correlation_time_s);
    if (c.lag_s.empty()) return std::string("      -");
    return ">" + fmt("%6.2f", c.lag_s.back());
  };
  for (size_t i = 0; i < a.tracks.size(); ++i) {
    const auto& t = a.tracks[i];
    const auto& s = a.stats[i];
    std::printf("%-9s %6zu %6zu %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %s %s\n",
                t.name.c_str(), t.used(), t.excluded, 1e3 * s.mean_error, 1e3 * s.x.sigma,
                1e3 * s.y.sigma, 1e3 * s.x.bias, 1e3 * s.y.bias, 1e3 * s.rms_error,
                1e3 * s.p95_error, 1e3 * s.max_error, tau(s.acf_x).c_str(), tau(s.acf_y).c_str());
  }
  for (const auto& group : {&a.tracks, &a.skipped}) {
    for (const auto& t : *group) {
      if (t.excluded_by.empty()) continue;
      std::string why;
      for (const auto& [name, n] : t.excluded_by)
        why += (why.empty() ? "" : ", ") + name + " " + std::to_string(n);
      std::printf("  %s: %zu of %zu excluded (%s)%s\n", t.name.c_str(), t.excluded, t.samples,
                  why.c_str(), group == &a.skipped ? ": skipped, fewer than 2 usable" : "");
    }
  }
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

// Plot data and plots of one track under dir/<track>/; returns the files written (relative).
std::vector<std::string> write_track(const std::string& dir, const std::string& format,
                                     const sim::Track& t, const sim::TrackStats& s) {
  const fs::path tdir = fs::absolute(fs::path(dir) / t.name);
  fs::create_directories(tdir);
  const std::string d = tdir.string() + "/";
  std::vector<std::string> files;
  auto rel = [&](const std::string& f) { return t.name + "/" + f; };

  std::string series = "t_s,x_m,y_m,x_ref_m,y_ref_m,ex_mm,ey_mm,e_mm\n";
  for (size_t i = 0; i < s.n; ++i) {
    // A blank line where excluded samples leave a hole: gnuplot breaks its lines there (numpy
    // and pandas skip blank lines).
    if (i > 0 && t.index[i] != t.index[i - 1] + 1) series += "\n";
    series += num(t.t_s[i]) + "," + num(t.x_m[i]) + "," + num(t.y_m[i]) + "," + num(t.x_ref_m[i]) +
              "," + num(t.y_ref_m[i]) + "," + num(1e3 * s.ex[i]) + "," + num(1e3 * s.ey[i]) + "," +
              num(1e3 * s.e[i]) + "\n";
  }
  plot::write_file_atomic(d + "series.csv", series);
  files.push_back(rel("series.csv"));
  const bool have_acf = !s.acf_x.r.empty() && !s.acf_y.r.empty();
  if (have_acf) {
    std::string acf = "lag_s,r_x,r_y\n";
    for (size_t k = 0; k < s.acf_x.r.size(); ++k)
      acf += num(s.acf_x.lag_s[k]) + "," + num(s.acf_x.r[k]) + "," + num(s.acf_y.r[k]) + "\n";
    plot::write_file_atomic(d + "acf.csv", acf);
    files.push_back(rel("acf.csv"));
  }
  for (const auto& [axis, h] : {std::pair<const char*, const sim::Histogram*>{"x", &s.hist_x},
                                std::pair<const char*, const sim::Histogram*>{"y", &s.hist_y}}) {
    std::string csv = "centre_mm,count,gaussian\n";
    for (size_t i = 0; i < h->counts.size(); ++i)
      csv += num(1e3 * h->centre(i)) + "," + std::to_string(h->counts[i]) + "," +
             num(h->gaussian[i]) + "\n";
    plot::write_file_atomic(d + "hist_" + axis + ".csv", csv);
    files.push_back(rel(std::string("hist_") + axis + ".csv"));
  }

  const std::string head = "set datafile separator ','\nset datafile columnheaders\nset grid\n";
  const std::string ser = "'" + d + "series.csv'";
  const std::string label = t.carrier >= 0 ? "carrier " + std::to_string(t.carrier) : "run";
  struct Plot {
    std::string name, script;
  };
  std::vector<Plot> plots;
  plots.push_back(
      {"xy_path", head +
                      "set size ratio -1\nset xlabel 'X (m)'\nset ylabel 'Y (m)'\n"
                      "set title '" +
                      label +
                      ": XY path, estimate and truth (XY table: Fig. 6B; robot: Fig. 13D)'\n"
                      "plot " +
                      ser +
                      " u 4:5 w l lw 2 lc rgb 'red' t 'truth', '' u 2:3 w p pt 7 "
                      "ps 0.3 lc rgb 'blue' t 'estimate'"});
  plots.push_back({"x_t", head + "set xlabel 'time (s)'\nset ylabel 'X (m)'\nset title '" + label +
                              ": X against time (Fig. 13A)'\nplot " + ser +
                              " u 1:4 w l lw 2 lc rgb 'red' t 'truth', '' u 1:2 w l lc rgb "
                              "'blue' t 'estimate'"});
  plots.push_back({"y_t", head + "set xlabel 'time (s)'\nset ylabel 'Y (m)'\nset title '" + label +
                              ": Y against time (Fig. 13B)'\nplot " + ser +
                              " u 1:5 w l lw 2 lc rgb 'red' t 'truth', '' u 1:3 w l lc rgb "
                              "'blue' t 'estimate'"});
  plots.push_back(
      {"error_t", head + "set xlabel 'time (s)'\nset ylabel 'error (mm)'\nset title '" + label +
                      ": residuals against time (p95 " + fmt("%.3f", 1e3 * s.p95_error) +
                      " mm, nearest rank)'\nplot " + ser +
                      " u 1:6 w l t 'e_X', '' u 1:7 w l t 'e_Y', '' u 1:8 w l lc rgb 'black' t "
                      "'|e|', " +
                      num(1e3 * s.p95_error) + " w l dt 2 lc rgb 'black' t 'p95'"});
  if (have_acf) {
    const std::string acf = "'" + d + "acf.csv'";
    auto panel = [&](const char* axis, int col, const sim::Autocorrelation& c) {
      const std::string tau = c.correlation_time_s ? fmt("%.2f s", *c.correlation_time_s)
                                                   : "> " + fmt("%.2f s", c.lag_s.back());
      return "set title '(" + std::string(col == 2 ? "A" : "B") + ") " + label +
             ": autocorrelation of the " + axis +
             " residuals, r(1) = " + fmt("%.3f", c.r.size() > 1 ? c.r[1] : 1.0) +
             ", r < 1/e after " + tau + "'\nplot " + acf + " u 1:" + std::to_string(col) +
             " w impulses lw 2 lc rgb 'blue' t 'r(k)', " + num(c.band95) +
             " w l dt 2 lc rgb "
             "'black' t '95 % band of white noise', " +
             num(-c.band95) +
             " w l dt 2 lc rgb 'black' notitle, exp(-1) w l dt 3 lc rgb "
             "'red' t '1/e'\n";
    };
    plots.push_back({"autocorrelation",
                     head +
                         "set multiplot layout 2,1\nset xlabel 'lag (s)'\nset ylabel "
                         "'normalised autocorrelation'\nset yrange [*:1.05]\n" +
                         panel("X", 2, s.acf_x) + panel("Y", 3, s.acf_y) + "unset multiplot"});
  }
  auto hpanel = [&](const char* axis, const char* tag, const sim::Histogram& h,
                    const sim::AxisStats& a) {
    const std::string file = "'" + d + "hist_" + axis + ".csv'";
    const double mu = 1e3 * a.bias, sg = 1e3 * a.sigma, w = 1e3 * h.width;
    std::string gauss;
    if (a.sigma > 0)
      gauss = ", " + num(static_cast<double>(s.n) * w / (sg * std::sqrt(2 * std::numbers::pi))) +
              "*exp(-0.5*((x-(" + num(mu) + "))/" + num(sg) + ")**2) w l lw 2 lc rgb 'red' t " +
              "'Gaussian, same mean and sigma'";
    const std::string ax = axis[0] == 'x' ? "X" : "Y";
    return "set title '(" + std::string(tag) + ") " + label + ": " + ax + " error, bias " +
           fmt("%.3f", mu) + " mm, sigma_" + ax + " = " + fmt("%.3f", sg) + " mm'\nset xlabel 'e_" +
           ax + " (mm)'\nset boxwidth " + num(w) + "\nset xrange [" + num(1e3 * h.lo) + ":" +
           num(1e3 * h.lo + w * static_cast<double>(h.counts.size())) + "]\nplot " + file +
           " u 1:2 w boxes fs solid 0.5 lc rgb 'blue' t 'count'" + gauss + "\n";
  };
  plots.push_back(
      {"histograms", head +
                         "set multiplot layout 1,2\nset key below\nset ylabel 'count'\nset "
                         "samples 400\n" +
                         hpanel("x", "A", s.hist_x, s.x) + hpanel("y", "B", s.hist_y, s.y) +
                         "unset multiplot"});
  for (const auto& p : plots) {
    const std::string file = d + p.name + "." + format;
    const std::string err =
        format == "svg" ? plot::gnuplot_svg(file, p.script) : plot::gnuplot_png(file, p.script);
    if (!err.empty()) {
      std::fprintf(stderr, "hypercube analyze: warning: %s\n", err.c_str());
      continue;
    }
    files.push_back(rel(p.name + "." + format));
  }
  return files;
}

int run_analyze(const AnalyzeOpts& o) {
  sim::AnalyzeOptions ao;
  ao.max_lag_s = o.max_lag_s;
  ao.histogram_bins = o.bins;
  sim::Analysis a;
  // Everything is read and checked before anything is written: bad input leaves no files.
  try {
    if (fs::is_directory(o.input)) {
      if (!o.set.empty())
        throw sim::AnalyzeError("--set applies to a frame log of `hypercube hil`, not to a set");
      a = load_vector_set(o, ao);
    } else {
      if (!o.calibration.empty())
        throw sim::AnalyzeError(
            "--calibration applies to a vector set (it re-runs the firmware "
            "core on the set's ADC codes), not to a recorded run");
      if (o.carrier >= 0 && o.set.empty() && o.mocap.file.empty())
        throw sim::AnalyzeError(
            "--carrier applies to a vector set or a frame log with --set, not to a recorded run");
      if (!fs::exists(o.input))
        throw sim::AnalyzeError(o.input +
                                ": no such file or folder (give a vector set folder or "
                                "a recorded-run CSV)");
      if (!o.mocap.file.empty()) {
        if (!o.set.empty()) throw sim::AnalyzeError("--mocap and --set: give one reference");
        a = load_recording_with_mocap(o, ao);
      }
      const std::string text = o.mocap.file.empty() ? read_text(o.input) : std::string();
      if (!o.mocap.file.empty()) {
      } else if (!o.set.empty()) {
        a = load_frame_log(text, o, ao);
      } else if (text.rfind("frame_index,received,", 0) == 0) {
        throw sim::AnalyzeError(o.input +
                                ": a frame log of `hypercube hil`: its truth is the set's, give "
                                "the set it ran with --set SET");
      } else if (text.rfind(
                     hil::recording_columns().front() + "," + hil::recording_columns()[1] + ",",
                     0) == 0) {
        throw sim::AnalyzeError(o.input +
                                ": a recording of `hypercube record`: it holds no reference to "
                                "measure against; give the motion capture with --mocap FILE --led "
                                "X,Y,Z (docs/mocap.md)");
      } else {
        a = sim::analyze_recorded_run(text, o.input, ao);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hypercube analyze: %s\n", e.what());
    return 2;
  }
  for (const auto& n : a.notes) std::fprintf(stderr, "hypercube analyze: note: %s\n", n.c_str());
  print_table(a);
  nlohmann::json summary = sim::summary_json(a);
  if (!o.out.empty()) {
    try {
      fs::create_directories(o.out);
      nlohmann::json files = nlohmann::json::array();
      for (size_t i = 0; i < a.tracks.size(); ++i) {
        std::fprintf(stderr, "hypercube analyze: plotting %s\n", a.tracks[i].name.c_str());
        for (const auto& f : write_track(o.out, o.format, a.tracks[i], a.stats[i]))
          files.push_back(f);
      }
      summary["files"] = files;
      // Last, so a summary.json present means every file listed in it was written.
      plot::write_file_atomic(o.out + "/summary.json", summary.dump(1) + "\n");
      std::printf("wrote %s/summary.json and %zu files\n", o.out.c_str(), files.size());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "hypercube analyze: %s\n", e.what());
      return 2;
    }
  }
  if (o.budget_mm >= 0) {
    bool over = false;
    for (size_t i = 0; i < a.tracks.size(); ++i) {
      const double p95 = 1e3 * a.stats[i].p95_error;
      const bool ok = p95 <= o.budget_mm;
      over = over || !ok;
      std::printf("budget %s: p95 %.3f mm %s %.3f mm: %s\n", a.tracks[i].name.c_str(), p95,
                  ok ? "<=" : ">", o.budget_mm, ok ? "ok" : "EXCEEDED");
    }
    if (over) return 1;
  }
  return 0;
}

const CommandRegistrar reg(60, [](CLI::App& app) {
  auto o = std::make_shared<AnalyzeOpts>();
  CLI::App* c = app.add_subcommand(
      "analyze", "Accuracy against ground truth (vector set or recorded run): stats, plots, JSON");
  c->add_option("input", o->input,
                "vector set folder (frames.csv vs truth.csv) or recorded-run CSV")
      ->required();
  c->add_option("-o,--out", o->out,
                "output folder: summary.json, per track <name>/ plots and their data (CSV)");
  c->add_option("--set", o->set,
                "input is a frame log of `hypercube hil` or a recording of `hypercube record "
                "--drive SET`: the vector set it ran (its truth)")
      ->check(CLI::ExistingDirectory);
  c->add_option("--carrier", o->carrier, "vector set: analyse only this carrier (0 or 1)")
      ->check(IntegerIn(0, 1));
  c->add_option("--calibration", o->calibration,
                "vector set: re-run the firmware core on the set's ADC codes with this "
                "calibration file (hypercube calibrate)");
  c->add_option("--format", o->format, "plot format")
      ->check(CLI::IsMember({"png", "svg"}))
      ->capture_default_str();
  c->add_option("--budget-mm", o->budget_mm,
                "exit 1 if a track's 95th-percentile Euclidean error exceeds this (mm)")
      ->check(NumberIn(0, 1e9));
  c->add_option("--max-lag-s", o->max_lag_s, "autocorrelation lags up to this (s)")
      ->check(NumberAbove(0, 1e6))
      ->capture_default_str();
  add_mocap_options(c, o->mocap);
  c->add_option("--bins", o->bins, "histogram bins (0 = Freedman-Diaconis)")
      ->check(CountIn(0, 100000))
      ->capture_default_str();
  return std::make_pair(c, Runner([o] { return run_analyze(*o); }));
});

}  // namespace

}  // namespace hc::tools
